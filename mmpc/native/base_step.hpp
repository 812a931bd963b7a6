// The entry points of a differential-drive base (mmpc.base.DiffDriveModel): its reduced dynamics and its whole
// integration step. Included once, by kernel.cpp (one translation unit: Pinocchio's headers are parsed once).

#pragma once

#include "robot.hpp"

#include <pinocchio/algorithm/joint-configuration.hpp>

#include <cmath>
#include <cstdint>

namespace mmpc
{
  using RowMat = Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;

  // The dense reduced terms (the kernel's products before S's pattern was used): v = S eta, M_bar = S^T M S,
  // V_bar = S^T RNEA(q, v, Sdot eta). Kept as the oracle of the structured products below (mmpc_reduced_dense).
  template<typename Q, typename E, typename V, typename MB, typename VB>
  void reduced_terms_dense(
    Robot & r, const Q & q, const double * S, int m, const E & eta, V & v, MB & M_bar, VB & V_bar)
  {
    const int n = r.model.nv;
    const Eigen::Map<const RowMat> Sm(S, n, m);
    v.noalias() = Sm * eta;
    VectorXd a = VectorXd::Zero(n);
    const double thd = v[2];
    a[0] = -thd * v[1];
    a[1] = thd * v[0];
    const Eigen::MatrixXd MS = crba(r, q).lazyProduct(Sm);
    M_bar.noalias() = Sm.transpose().lazyProduct(MS);
    const VectorXd & h = rnea(r, q, v, a);
    V_bar.noalias() = Sm.transpose().lazyProduct(h);
  }

  // S's non-zero pattern by column into r.base (start, rows): every entry that is not 0, and the x, y rows of the
  // two drive columns, which the step rewrites from the yaw. Rows ascending.
  inline void s_pattern(Robot & r, const double * S, int m)
  {
    BaseWork & w = r.base;
    const int n = r.model.nv;
    w.start.clear();
    w.rows.clear();
    for (int j = 0; j < m; ++j)
    {
      w.start.push_back(static_cast<int>(w.rows.size()));
      for (int i = 0; i < n; ++i)
        if (S[i * m + j] != 0.0 || (i < 2 && j < 2))
          w.rows.push_back(i);
    }
    w.start.push_back(static_cast<int>(w.rows.size()));
  }

  // The reduced dynamics of a differential-drive base (mmpc.base.DiffDriveModel._terms, thesis eq. 3.24-3.25):
  // v = S eta, M_bar = S^T M S into r.base.Mb, V_bar = S^T RNEA(q, v, Sdot eta) into r.base.Vb, with Sdot eta =
  // (-thetadot v_y, thetadot v_x, 0, ...), thetadot = v[2] (the planar root x, y, yaw comes first). S: nv x m,
  // row-major, its pattern in r.base (s_pattern). `lower`: M_bar's lower triangle only (all a Cholesky reads).
  //
  // The products skip S's zeros: each entry is the sum of the dense product's non-zero terms in the dense
  // product's order (Eigen's coefficient-based product sums along the inner index one term after the other), and
  // the skipped terms are exact zeros, so the numbers are the dense ones (reduced_terms_dense; tests/
  // test_native_structured.py) at a fraction of the work: an arm column of S is one entry of M, a wheel column
  // four terms. M is read from the upper triangle CRBA fills (its lower one is the mirror: the same numbers).
  // v = S eta stays Eigen's matrix-vector product (its order is its own; it is cheap).
  template<typename Q, typename E, typename V>
  void reduced_terms(Robot & r, const Q & q, const double * S, int m, const E & eta, V & v, bool lower = false)
  {
    BaseWork & w = r.base;
    const int n = r.model.nv;
    const Eigen::Map<const RowMat> Sm(S, n, m);
    v.noalias() = Sm * eta;
    w.acc.setZero();
    const double thd = v[2];
    w.acc[0] = -thd * v[1];
    w.acc[1] = thd * v[0];
    // M's upper triangle (column-major: M(i, k) = M[min + max * n]) and h = RNEA(q, v, Sdot eta) in one sweep
    const double * M = r.pass.crba_rnea(r.model, r.data, q, v, w.acc).data();
    const VectorXd & h = r.data.tau;
    const int * rows = w.rows.data();
    const int * st = w.start.data();
    double * MS = w.MS.data();
    for (int j = 0; j < m; ++j)
    { // MS(:, j): the terms k of S's column j one after the other (each entry's sum in k order)
      double * col = MS + j * n;
      if (st[j] == st[j + 1])
        for (int i = 0; i < n; ++i)
          col[i] = 0.0;
      for (int t = st[j]; t < st[j + 1]; ++t)
      {
        const int k = rows[t];
        const double sk = S[k * m + j];
        const double * up = M + k * n; // M(0..k, k): column k's upper part
        if (t == st[j])
        {
          for (int i = 0; i <= k; ++i)
            col[i] = up[i] * sk;
          for (int i = k + 1; i < n; ++i)
            col[i] = M[k + i * n] * sk; // M(i, k) = M(k, i), row k
        }
        else
        {
          for (int i = 0; i <= k; ++i)
            col[i] += up[i] * sk;
          for (int i = k + 1; i < n; ++i)
            col[i] += M[k + i * n] * sk;
        }
      }
    }
    for (int b = 0; b < m; ++b)
      for (int a = lower ? b : 0; a < m; ++a)
      {
        double s = 0.0;
        if (st[a] < st[a + 1])
        {
          s = S[rows[st[a]] * m + a] * MS[rows[st[a]] + b * n];
          for (int t = st[a] + 1; t < st[a + 1]; ++t)
            s += S[rows[t] * m + a] * MS[rows[t] + b * n];
        }
        w.Mb(a, b) = s;
      }
    for (int a = 0; a < m; ++a)
    {
      double s = 0.0;
      if (st[a] < st[a + 1])
      {
        s = S[rows[st[a]] * m + a] * h[rows[st[a]]];
        for (int t = st[a] + 1; t < st[a + 1]; ++t)
          s += S[rows[t] * m + a] * h[rows[t]];
      }
      w.Vb[a] = s;
    }
  }

  // The sum of t[0..k) as Eigen's vectorized redux sums a contiguous product (Redux.h, LinearVectorizedTraversal,
  // no unrolling, 2-double packets: two packet accumulators, then lane 0 + lane 1, then the odd tail).
  inline double redux2(const double * t, int k)
  {
    const int a1 = (k / 2) * 2, a2 = (k / 4) * 4;
    if (a1 == 0)
      return t[0];
    double p0 = t[0], p1 = t[1];
    if (a1 > 2)
    {
      double r0 = t[2], r1 = t[3];
      for (int i = 4; i < a2; i += 4)
      {
        p0 = p0 + t[i];
        p1 = p1 + t[i + 1];
        r0 = r0 + t[i + 2];
        r1 = r1 + t[i + 3];
      }
      p0 = p0 + r0;
      p1 = p1 + r1;
      if (a1 > a2)
      {
        p0 = p0 + t[a2];
        p1 = p1 + t[a2 + 1];
      }
    }
    double res = p0 + p1;
    for (int i = a1; i < k; ++i)
      res = res + t[i];
    return res;
  }

  // Eigen's LLT<MatrixXd> of an n x n matrix with n <= 8 and its solve, restated without the dynamic-size
  // machinery: llt_inplace<double, Lower>::unblocked (n < 32), then LLT::solve's two triangular_solve_vector
  // calls in one panel (EIGEN_TUNE_TRIANGULAR_PANEL_WIDTH = 8), each operation Eigen's in Eigen's order, so the
  // same bits (tests/test_native_structured.py against Eigen's LLT). A: column-major, its lower triangle read;
  // L: n x n work (column-major); x: the right-hand side in, the solution out. False where Eigen reports a
  // non-positive pivot (NumericalIssue).
  inline bool llt_solve_small(const double * A, int n, double * L, double * x)
  {
    for (int j = 0; j < n; ++j)
      for (int i = j; i < n; ++i)
        L[i + j * n] = A[i + j * n];
    for (int k = 0; k < n; ++k)
    {
      double x_ = L[k + k * n];
      if (k > 0)
      { // A10.squaredNorm(): a strided row, summed in order
        double s = L[k] * L[k];
        for (int j = 1; j < k; ++j)
          s += L[k + j * n] * L[k + j * n];
        x_ -= s;
      }
      if (x_ <= 0.0)
        return false;
      L[k + k * n] = x_ = std::sqrt(x_);
      const int rs = n - k - 1;
      if (k > 0 && rs > 0) // A21 -= A20 * A10^T: column-major GEMV (or a dot when rs = 1), alpha = -1
        for (int i = k + 1; i < n; ++i)
        {
          double c = L[i] * L[k];
          for (int j = 1; j < k; ++j)
            c += L[i + j * n] * L[k + j * n];
          L[i + k * n] = L[i + k * n] + -1.0 * c;
        }
      for (int i = k + 1; i < n; ++i)
        L[i + k * n] /= x_;
    }
    for (int i = 0; i < n; ++i) // L y = b (column-major, lower)
      if (x[i] != 0.0)
      {
        x[i] /= L[i + i * n];
        for (int s = i + 1; s < n; ++s)
          x[s] -= x[i] * L[s + i * n];
      }
    double t[8];
    for (int k = 0; k < n; ++k) // L^T x = y (row-major, upper)
    {
      const int i = n - k - 1, s = i + 1;
      if (k > 0)
      {
        for (int j = 0; j < k; ++j)
          t[j] = L[(s + j) + i * n] * x[s + j];
        x[i] -= redux2(t, k);
      }
      if (x[i] != 0.0)
        x[i] /= L[i + i * n];
    }
    return true;
  }

  // reduced_terms from plain arrays (mmpc_reduced; S's pattern taken from the buffer at every call).
  inline void reduced(
    void * robot, const double * q, const double * S, int m, const double * eta, double * v, double * M_bar,
    double * V_bar)
  {
    Robot & r = *static_cast<Robot *>(robot);
    r.base.size(r.model.nq, r.model.nv, m);
    s_pattern(r, S, m);
    Map vm(v, r.model.nv);
    reduced_terms(r, CMap(q, r.model.nq), S, m, CMap(eta, m), vm);
    Eigen::Map<RowMat>(M_bar, m, m) = r.base.Mb;
    Map(V_bar, m) = r.base.Vb;
  }

  // One step of a differential-drive base or mobile manipulator (mmpc.base.DiffDriveModel.native_step): the
  // rates (v, etadot) = (S eta, M_bar^-1 (tau - V_bar)) (eq. 3.27) at every stage, S's x, y rows refilled from
  // the yaw (DiffDriveModel._fill_S), configurations advanced with Pinocchio's integrate; RK4 (stages = 4) or
  // semi-implicit Euler (1) in the order of mmpc.sim.integrators. Returns 0, or 1 when M_bar is not positive
  // definite.
  struct BaseStepArgs
  {
    void * robot;
    double * S;       // nv x m, row-major: the caller's buffer with the constant entries; rows 0-1 written here
    const double * u; // ux0, uy0, ux1, uy1: S[0:2, 0:2] = R(yaw) [u0 u1]
    int32_t m;
    int32_t yaw_q;
    int32_t stages;
    int32_t pad;
    double dt;
    const double * q; // nq
    const double * eta;
    const double * tau;
    double * q_next;
    double * eta_next;
    double * deta; // etadot at the start of the step (the recorded acceleration)
  };

  // The body of base_step(): one step from (q, eta) under tau into (q_next, eta_next), etadot at q into deta.
  // S, u, m, yaw_q, stages, dt as in BaseStepArgs. Returns 0, or 1 when M_bar is not positive definite. Its
  // work arrays are the robot's (r.base): no allocation.
  inline int base_step_core(
    Robot & r, double * S_buf, const double * u, int m, int yaw_q, int stages, double dt, const double * q_in,
    const double * eta_in, const double * tau_in, double * q_out, double * eta_out, double * deta_out)
  {
    const int nq = r.model.nq, nv = r.model.nv;
    BaseWork & W = r.base;
    W.size(nq, nv, m);
    s_pattern(r, S_buf, m);
    const Eigen::Map<const RowMat> S(S_buf, nv, m);
    W.q0 = CMap(q_in, nq);
    const VectorXd & q = W.q0;
    const CMap w(eta_in, m), tau(tau_in, m);
    auto rates = [&](const VectorXd & qq, const auto & ww, VectorXd & dq, VectorXd & dw) {
      const double th = qq[yaw_q], c = std::cos(th), sn = std::sin(th);
      S_buf[0] = c * u[0] - sn * u[1];
      S_buf[m] = sn * u[0] + c * u[1];
      S_buf[1] = c * u[2] - sn * u[3];
      S_buf[m + 1] = sn * u[2] + c * u[3];
      reduced_terms(r, qq, S_buf, m, ww, dq, true);
      W.rhs = tau - W.Vb;
      if (m <= 8)
      {
        if (!llt_solve_small(W.Mb.data(), m, W.L.data(), W.rhs.data()))
          return false;
        dw = W.rhs;
        return true;
      }
      W.llt.compute(W.Mb); // reads the lower triangle only
      if (W.llt.info() != Eigen::Success)
        return false;
      dw = W.llt.solve(W.rhs);
      return true;
    };
    auto integrate = [&](const VectorXd & dv, VectorXd & out) {
      pinocchio::integrate<double, 0, pinocchio::JointCollectionDefaultTpl, VectorXd, VectorXd, VectorXd>(
        r.model, q, dv, out);
    };
    VectorXd &dq1 = W.dq1, &dq2 = W.dq2, &dq3 = W.dq3, &dq4 = W.dq4, &dv = W.dv;
    VectorXd &dw1 = W.dw1, &dw2 = W.dw2, &dw3 = W.dw3, &dw4 = W.dw4, &ws = W.ws, &qs = W.qs, &qn = W.qn, &wn = W.wn;
    if (!rates(q, w, dq1, dw1))
      return 1;
    if (stages == 1)
    { // semi_implicit_euler_step_rate with tangent = S(q) w+ (S is still filled at q)
      wn = w + dt * dw1;
      dv.noalias() = dt * (S * wn);
      integrate(dv, qn);
    }
    else
    { // rk4_step_rate
      const double h2 = 0.5 * dt, s = dt / 6.0;
      dv = h2 * dq1;
      integrate(dv, qs);
      ws = w + h2 * dw1;
      if (!rates(qs, ws, dq2, dw2))
        return 1;
      dv = h2 * dq2;
      integrate(dv, qs);
      ws = w + h2 * dw2;
      if (!rates(qs, ws, dq3, dw3))
        return 1;
      dv = dt * dq3;
      integrate(dv, qs);
      ws = w + dt * dw3;
      if (!rates(qs, ws, dq4, dw4))
        return 1;
      dv = s * (((dq1 + 2.0 * dq2) + 2.0 * dq3) + dq4);
      integrate(dv, qn);
      wn = w + s * (((dw1 + 2.0 * dw2) + 2.0 * dw3) + dw4);
    }
    Map(q_out, nq) = qn;
    Map(eta_out, m) = wn;
    Map(deta_out, m) = dw1;
    return 0;
  }

  inline int base_step(BaseStepArgs * a)
  {
    Robot & r = *static_cast<Robot *>(a->robot);
    return base_step_core(
      r, a->S, a->u, a->m, a->yaw_q, a->stages, a->dt, a->q, a->eta, a->tau, a->q_next, a->eta_next, a->deta);
  }
} // namespace mmpc

extern "C" {

void mmpc_reduced(
  void * robot, const double * q, const double * S, int m, const double * eta, double * v, double * M_bar,
  double * V_bar)
{
  mmpc::reduced(robot, q, S, m, eta, v, M_bar, V_bar);
}

// x = A^-1 x for an SPD n x n A (column-major, its lower triangle read) by the step's solver (eigen = 0: the
// restated LLT of llt_solve_small, n <= 8) or by Eigen's LLT (eigen = 1): the test of their equality. Returns 0,
// 1 where the factorization fails, 2 for n outside 1..8.
int mmpc_spd_solve(int n, const double * A, double * x, int eigen)
{
  if (n < 1 || n > 8)
    return 2;
  if (eigen)
  {
    const Eigen::LLT<Eigen::MatrixXd> llt(Eigen::Map<const Eigen::MatrixXd>(A, n, n));
    if (llt.info() != Eigen::Success)
      return 1;
    mmpc::Map(x, n) = llt.solve(mmpc::VectorXd(mmpc::CMap(x, n)));
    return 0;
  }
  double L[64];
  return mmpc::llt_solve_small(A, n, L, x) ? 0 : 1;
}

// The dense products of the reduced terms (the oracle of the structured ones: tests/test_native.py).
void mmpc_reduced_dense(
  void * robot, const double * q, const double * S, int m, const double * eta, double * v, double * M_bar,
  double * V_bar)
{
  mmpc::Robot & r = *static_cast<mmpc::Robot *>(robot);
  Eigen::Map<mmpc::RowMat> Mb(M_bar, m, m);
  mmpc::Map Vb(V_bar, m), vm(v, r.model.nv);
  mmpc::reduced_terms_dense(r, mmpc::CMap(q, r.model.nq), S, m, mmpc::CMap(eta, m), vm, Mb, Vb);
}

int mmpc_base_step(mmpc::BaseStepArgs * a)
{
  return mmpc::base_step(a);
}

} // extern "C"
