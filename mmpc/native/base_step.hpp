// The entry points of a differential-drive base (mmpc.base.DiffDriveModel): its reduced dynamics and its whole
// integration step. Included once, by kernel.cpp (one translation unit: Pinocchio's headers are parsed once).

#pragma once

#include "robot.hpp"

#include <pinocchio/algorithm/joint-configuration.hpp>

#include <cmath>
#include <cstdint>

namespace mmpc
{
  // The body of reduced() below: v = S eta, M_bar = S^T M S, V_bar = S^T RNEA(q, v, Sdot eta).
  template<typename Q, typename E, typename V, typename MB, typename VB>
  void reduced_terms(Robot & r, const Q & q, const double * S, int m, const E & eta, V & v, MB & M_bar, VB & V_bar)
  {
    const int n = r.model.nv;
    using RowMat = Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;
    const Eigen::Map<const RowMat> Sm(S, n, m);
    v.noalias() = Sm * eta;
    VectorXd a = VectorXd::Zero(n);
    const double thd = v[2];
    a[0] = -thd * v[1];
    a[1] = thd * v[0];
    // coefficient-wise products: at these sizes Eigen's blocked GEMM costs more than the arithmetic
    const Eigen::MatrixXd MS = crba(r, q).lazyProduct(Sm);
    M_bar.noalias() = Sm.transpose().lazyProduct(MS);
    const VectorXd & h = rnea(r, q, v, a);
    V_bar.noalias() = Sm.transpose().lazyProduct(h);
  }

  // The reduced dynamics of a differential-drive base (mmpc.base.DiffDriveModel._terms, thesis eq. 3.24-3.25):
  // v = S eta, M_bar = S^T M S, V_bar = S^T RNEA(q, v, Sdot eta) with Sdot eta = (-thetadot v_y, thetadot v_x,
  // 0, ...), thetadot = v[2] (the planar root x, y, yaw comes first). S: nv x m, row-major.
  inline void reduced(
    void * robot, const double * q, const double * S, int m, const double * eta, double * v, double * M_bar,
    double * V_bar)
  {
    Robot & r = *static_cast<Robot *>(robot);
    using RowMat = Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;
    Eigen::Map<RowMat> Mb(M_bar, m, m);
    Map Vb(V_bar, m), vm(v, r.model.nv);
    reduced_terms(r, CMap(q, r.model.nq), S, m, CMap(eta, m), vm, Mb, Vb);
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
  // S, u, m, yaw_q, stages, dt as in BaseStepArgs. Returns 0, or 1 when M_bar is not positive definite.
  inline int base_step_core(
    Robot & r, double * S_buf, const double * u, int m, int yaw_q, int stages, double dt, const double * q_in,
    const double * eta_in, const double * tau_in, double * q_out, double * eta_out, double * deta_out)
  {
    const int nq = r.model.nq, nv = r.model.nv;
    using RowMat = Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;
    const Eigen::Map<const RowMat> S(S_buf, nv, m);
    const VectorXd q = CMap(q_in, nq), w = CMap(eta_in, m), tau = CMap(tau_in, m);
    RowMat Mb(m, m);
    VectorXd Vb(m), dq1(nv), dq2(nv), dq3(nv), dq4(nv), dw1(m), dw2(m), dw3(m), dw4(m), qs(nq), qn(nq), wn(m);
    Eigen::LLT<Eigen::MatrixXd> llt(m);
    auto rates = [&](const VectorXd & qq, const VectorXd & ww, VectorXd & dq, VectorXd & dw) {
      const double th = qq[yaw_q], c = std::cos(th), sn = std::sin(th);
      S_buf[0] = c * u[0] - sn * u[1];
      S_buf[m] = sn * u[0] + c * u[1];
      S_buf[1] = c * u[2] - sn * u[3];
      S_buf[m + 1] = sn * u[2] + c * u[3];
      reduced_terms(r, qq, S_buf, m, ww, dq, Mb, Vb);
      llt.compute(Mb);
      if (llt.info() != Eigen::Success)
        return false;
      dw = llt.solve(tau - Vb);
      return true;
    };
    auto integrate = [&](const VectorXd & dv, VectorXd & out) {
      pinocchio::integrate<double, 0, pinocchio::JointCollectionDefaultTpl, VectorXd, VectorXd, VectorXd>(
        r.model, q, dv, out);
    };
    if (!rates(q, w, dq1, dw1))
      return 1;
    if (stages == 1)
    { // semi_implicit_euler_step_rate with tangent = S(q) w+ (S is still filled at q)
      wn = w + dt * dw1;
      integrate(VectorXd(dt * (S * wn)), qn);
    }
    else
    { // rk4_step_rate
      const double h2 = 0.5 * dt, s = dt / 6.0;
      integrate(VectorXd(h2 * dq1), qs);
      if (!rates(qs, VectorXd(w + h2 * dw1), dq2, dw2))
        return 1;
      integrate(VectorXd(h2 * dq2), qs);
      if (!rates(qs, VectorXd(w + h2 * dw2), dq3, dw3))
        return 1;
      integrate(VectorXd(dt * dq3), qs);
      if (!rates(qs, VectorXd(w + dt * dw3), dq4, dw4))
        return 1;
      integrate(VectorXd(s * (((dq1 + 2.0 * dq2) + 2.0 * dq3) + dq4)), qn);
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

int mmpc_base_step(mmpc::BaseStepArgs * a)
{
  return mmpc::base_step(a);
}

} // extern "C"
