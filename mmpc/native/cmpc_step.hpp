// fl-cmpc's step around its QP in one call (mmpc.control.constrained.ConstrainedMPC with the kernel; the Python
// object owns every buffer): the reference's samples (a MinTimeReference's knots), the delay prediction (RK4 of ABA), M = CRBA, n = nonLinearEffects, the condensed
// gradient, the torque rows' values, every row's bounds (speed, position, the viability rows), the unconstrained
// minimiser -H⁻¹ g and its row test, and when that meets every row, tau = RNEA(q, v, a₀) and its clip. When it
// does not, either the QP stage runs here too (cmpc_qp.hpp, DAQP's C API: qp_tau set) or the caller solves the
// QPs with the spec's solver (Python; mmpc_cmpc_state_rows_ok tests the torque-only QP's solution on the other
// rows) and calls mmpc_cmpc_torque for the torque.
// The elementwise arithmetic follows the Python path's operation order (no fused multiply-add: -ffp-contract=off)
// and CRBA/nonLinearEffects/ABA/RNEA are libpinocchio's instantiations, so the prediction, M, n, the bounds and
// the torque of a given a₀ are the Python path's bit for bit; the gradient's and H⁻¹ g's sums are in another
// order than numpy's einsum/BLAS: equal to round-off. Included once, by kernel.cpp.

#pragma once

#include "robot.hpp"

#include <pinocchio/algorithm/rnea.hpp>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <limits>

namespace mmpc
{
  struct CmpcStepArgs
  {
    void * robot;       // the controller's model copy (NativeRobot)
    int32_t n;          // joints (nq == nv)
    int32_t N;          // horizon steps
    int32_t nb;         // input blocks; nz = n nb torque rows first
    int32_t m;          // all rows: nz torque rows, then n nb per state kind, then 2 per viable joint
    int32_t n_kinds;    // state kinds (kinds[i]: 0 speed, 1 position at the block ends)
    int32_t n_viable;   // joints with a viability row pair (brake_acceleration)
    int32_t feedforward; // 0: the reference's sampled acceleration, 1: its mean over each step
    int32_t has_prev;   // x_prev holds the previous plan (for the viability rows' linearization)
    int32_t status;     // out: 0 the unconstrained minimiser meets every row (tau, out written), 1 a QP is needed
    int32_t pad;
    double dt;          // Δ [s]
    double delay;       // [s]: predict over it (0: no prediction)
    double backoff;     // torque rows' back-off [N m]
    double eps;         // tolerance of the state rows' test
    double excess;      // out: max(tau - tau_max, tau_min - tau) (torque computed)
    // constants (set once)
    const double * G;       // (n, nb, 2N)
    const double * T;       // (N, nb)
    const double * kdt;     // (N,) [s]
    const double * H_inv;   // (nz, nz)
    const double * S_scale; // (m - nz,)
    const double * t_end;   // (nb,) [s]
    const double * tau_min;
    const double * tau_max;
    const double * v_max;
    const double * q_min;
    const double * q_max;
    const int32_t * kinds;  // (n_kinds,)
    const int32_t * viable; // (n_viable,)
    const double * brake;   // (n,) [rad/s²] (n_viable > 0)
    const double * pq_end;  // (nb,)
    const double * pv_end;  // (nb,)
    // step inputs
    const double * q_in;
    const double * v_in;
    const double * sent;    // the torque on its way (delay > 0)
    double * ref_pos; // (N + 1, n): the reference at t + kΔ (given, or written from the knots)
    double * ref_vel;
    double * ref_acc;
    double * x_prev;        // (nz,): the previous plan, and this step's once the torque is written
    // outputs
    double * q;   // the state planned from (predicted)
    double * v;
    double * nle;
    double * g;   // (nz,)
    double * C;   // (m, nz), row-major: the torque rows' and viability rows' values written
    double * lo;  // (m,)
    double * hi;
    double * x;   // (nz,): the unconstrained minimiser; mmpc_cmpc_torque reads a₀ = x[:n]
    double * tau; // unclipped
    double * out; // clipped
    // the reference's knots (MinTimeReference.constant_acceleration_knots), or ref_k = 0: the samples are given
    int32_t ref_k;  // intervals
    int32_t pad2;
    double t;       // [s]: the time planned for (after the delay)
    double ref_h;   // [s]: an interval
    double ref_duration;
    const double * times;     // (N + 1,) [s]: kΔ
    const double * knot_q;    // (ref_k + 1, n)
    const double * knot_v;    // (ref_k + 1, n)
    const double * knot_a;    // (ref_k, n)
    const double * ref_start; // (n,)
    const double * ref_goal;  // (n,)
    // the QP stage in the kernel (cmpc_qp.hpp: mmpc_cmpc_step runs it), or qp_tau = null: the caller solves the QPs
    void * qp_tau;            // a DaqpQP of nz rows (daqp_route.hpp)
    void * qp_full;           // a DaqpQP of m rows, null: no state rows
    const int32_t * warm_idx; // (nz,): the shifted warm start's index of the torque rows (StagedSolve._warm_index)
    double * z_tau;           // (nz,): the torque-only QP's multipliers (in: the previous ones, out: this step's)
    double * z_full;          // (m,): the full QP's
    double * z0;              // (m,): scratch, the shifted multipliers
    int32_t warm_start;       // start from the previous plan (StagedSolve.warm_start)
    int32_t has_z_tau;        // in/out: z_tau holds multipliers
    int32_t has_z_full;       // in/out
    int32_t stage;            // out: 0 no QP, 1 settled by the torque-only QP, 2 by the full QP (or its fallback)
    int32_t applied;          // out: the solution in x, 1 the torque-only QP's, 2 the full QP's
    int32_t qp_flag;          // out: DAQP's exit flag of the applied solution
    int32_t qp_iter;          // out: its iterations
    int32_t iterations;       // out: the step's QP iterations, every solve
    int32_t fallbacks;        // out: the step's QPs not solved
    int32_t cold_retries;     // out: the step's full QPs solved again cold
    // written with the torque: the controller's outputs (ConstrainedMPC.a_cmd, y, y_ref, v_ref) and x_prev = x
    double * a_cmd;           // (n,): x[:n]
    double * y;               // (n,): q_in
    double * y_ref;           // (n,): ref_pos[0]
    double * v_ref;           // (n,): ref_vel[0]
  };

  namespace cmpc
  {
    // ConstrainedMPC.predict: RK4 of ABA under `sent`, in steps of at most 1 ms, Python's operation order.
    inline void predict(Robot & r, CmpcStepArgs & a)
    {
      const int n = a.n;
      const int steps = std::max(1, static_cast<int>(std::ceil(a.delay / 1e-3 - 1e-9)));
      const double h = a.delay / steps, hh = 0.5 * h, h6 = h / 6.0;
      VectorXd q(n), v(n), a1(n), a2(n), a3(n), a4(n), q2(n), v2(n), q3(n), v3(n), q4(n), v4(n);
      const CMap tau(a.sent, n);
      for (int j = 0; j < n; ++j)
        q[j] = a.q_in[j], v[j] = a.v_in[j];
      for (int s = 0; s < steps; ++s)
      {
        a1 = aba(r, q, v, tau);
        for (int j = 0; j < n; ++j)
          q2[j] = q[j] + hh * v[j], v2[j] = v[j] + hh * a1[j];
        a2 = aba(r, q2, v2, tau);
        for (int j = 0; j < n; ++j)
          q3[j] = q[j] + hh * v2[j], v3[j] = v[j] + hh * a2[j];
        a3 = aba(r, q3, v3, tau);
        for (int j = 0; j < n; ++j)
          q4[j] = q[j] + h * v3[j], v4[j] = v[j] + h * a3[j];
        a4 = aba(r, q4, v4, tau);
        for (int j = 0; j < n; ++j)
        {
          const double dq = ((v[j] + 2.0 * v2[j]) + 2.0 * v3[j]) + v4[j];
          const double dv = ((a1[j] + 2.0 * a2[j]) + 2.0 * a3[j]) + a4[j];
          q[j] = q[j] + h6 * dq, v[j] = v[j] + h6 * dv;
        }
      }
      for (int j = 0; j < n; ++j)
        a.q[j] = q[j], a.v[j] = v[j];
    }

    // ClampedReference.sample_many of a MinTimeReference at t + kΔ: at rest before 0 and after the duration,
    // q_k + v_k τ + ½ a_k τ² inside, in numpy's operation order.
    inline void samples(CmpcStepArgs & a)
    {
      const int n = a.n;
      for (int i = 0; i <= a.N; ++i)
      {
        const double ts = a.t + a.times[i];
        double * p = a.ref_pos + i * n, * v = a.ref_vel + i * n, * acc = a.ref_acc + i * n;
        if (ts < 0.0 || ts > a.ref_duration)
        {
          const double * rest = ts < 0.0 ? a.ref_start : a.ref_goal;
          for (int j = 0; j < n; ++j)
            p[j] = rest[j], v[j] = 0.0, acc[j] = 0.0;
          continue;
        }
        int64_t k = static_cast<int64_t>(ts / a.ref_h);
        k = std::min<int64_t>(std::max<int64_t>(k, 0), a.ref_k - 1);
        const double tau = ts - static_cast<double>(k) * a.ref_h;
        for (int j = 0; j < n; ++j)
        {
          const double ak = a.knot_a[k * n + j];
          p[j] = (a.knot_q[k * n + j] + a.knot_v[k * n + j] * tau) + 0.5 * ak * tau * tau;
          v[j] = a.knot_v[k * n + j] + ak * tau;
          acc[j] = ak;
        }
      }
    }

    // ConstrainedMPC._brake_rows: the viability rows at the horizon's end, linearized at the previous plan's v_N.
    inline void brake_rows(CmpcStepArgs & a)
    {
      const int n = a.n, nb = a.nb, nz = n * nb;
      const int base = nz * (a.n_kinds + 1);
      const double t_end = a.N * a.dt;
      const double inf = std::numeric_limits<double>::infinity();
      for (int r = 0; r < a.n_viable; ++r)
      {
        const int j = a.viable[r];
        double v_end = a.v[j];
        if (a.has_prev)
        {
          double s = 0.0;
          for (int b = 0; b < nb; ++b)
            s += a.pv_end[b] * a.x_prev[b * n + j];
          v_end = v_end + s;
        }
        const double aj = a.brake[j];
        for (int side = 0; side < 2; ++side)
        {
          const double sign = side == 0 ? 1.0 : -1.0;
          const double k = std::max(sign * v_end, 0.0) / aj;
          double nrm = 0.0;
          for (int b = 0; b < nb; ++b)
          {
            const double c = a.pq_end[b] + k * a.pv_end[b];
            nrm += c * c;
          }
          const double scale = 1.0 / std::sqrt(nrm);
          const int row = base + 2 * r + side;
          double * Crow = a.C + static_cast<int64_t>(row) * nz;
          for (int b = 0; b < nb; ++b)
            Crow[b * n + j] = (a.pq_end[b] + k * a.pv_end[b]) * scale;
          const double free = a.q[j] + (t_end + k) * a.v[j];
          if (side == 0)
            a.lo[row] = -inf, a.hi[row] = (a.q_max[j] + 0.5 * aj * k * k - free) * scale;
          else
            a.lo[row] = (a.q_min[j] - 0.5 * aj * k * k - free) * scale, a.hi[row] = inf;
        }
      }
    }

    // StagedSolve._within on the rows after the torque rows: eps_abs outside their bounds at most.
    inline bool state_rows_ok(const CmpcStepArgs & a)
    {
      const int nz = a.n * a.nb;
      for (int i = nz; i < a.m; ++i)
      {
        const double * row = a.C + static_cast<int64_t>(i) * nz;
        double cx = 0.0;
        for (int k = 0; k < nz; ++k)
          cx += row[k] * a.x[k];
        if (!(cx >= a.lo[i] - a.eps && cx <= a.hi[i] + a.eps))
          return false;
      }
      return true;
    }

    // tau = RNEA(q, v, x[:n]), its excess over the limits and its clip; the outputs of the step.
    inline void torque(Robot & r, CmpcStepArgs & a)
    {
      const int n = a.n;
      Map(a.tau, n) = rnea(r, CMap(a.q, n), CMap(a.v, n), CMap(a.x, n));
      double excess = -std::numeric_limits<double>::infinity();
      for (int j = 0; j < n; ++j)
      {
        excess = std::max(excess, std::max(a.tau[j] - a.tau_max[j], a.tau_min[j] - a.tau[j]));
        a.out[j] = std::min(std::max(a.tau[j], a.tau_min[j]), a.tau_max[j]);
      }
      a.excess = excess;
      for (int j = 0; j < n; ++j)
        a.a_cmd[j] = a.x[j], a.y[j] = a.q_in[j], a.y_ref[j] = a.ref_pos[j], a.v_ref[j] = a.ref_vel[j];
      for (int i = 0; i < n * a.nb; ++i)
        a.x_prev[i] = a.x[i];
    }
  } // namespace cmpc

  inline int cmpc_step(CmpcStepArgs & a)
  {
    Robot & r = *static_cast<Robot *>(a.robot);
    const int n = a.n, N = a.N, nb = a.nb, nz = n * nb, m = a.m;
    if (a.ref_k > 0)
      cmpc::samples(a);
    if (a.delay > 0.0)
      cmpc::predict(r, a);
    else
      for (int j = 0; j < n; ++j)
        a.q[j] = a.q_in[j], a.v[j] = a.v_in[j];
    const CMap qm(a.q, n), vm(a.v, n);
    const CRef q(qm), v(vm);
    const Eigen::MatrixXd & M = crba(r, q);
    Map(a.nle, n) = pinocchio::nonLinearEffects<double, 0, pinocchio::JointCollectionDefaultTpl, CRef, CRef>(
      r.model, r.data, q, v);
    // the gradient g = G E − Tᵀ a_ref (condensing.gradient), E the free response's errors
    for (int b = 0; b < nb; ++b)
      for (int j = 0; j < n; ++j)
      {
        const double * Gj = a.G + (static_cast<int64_t>(j) * nb + b) * 2 * N;
        double s = 0.0;
        for (int k = 0; k < N; ++k)
        {
          const double e = (a.q[j] + a.kdt[k] * a.v[j]) - a.ref_pos[(k + 1) * n + j];
          s += Gj[k] * e;
        }
        for (int k = 0; k < N; ++k)
          s += Gj[N + k] * (a.v[j] - a.ref_vel[(k + 1) * n + j]);
        double f = 0.0;
        for (int k = 0; k < N; ++k)
        {
          const double acc = a.feedforward ? (a.ref_vel[(k + 1) * n + j] - a.ref_vel[k * n + j]) / a.dt
                                           : a.ref_acc[k * n + j];
          f += a.T[k * nb + b] * acc;
        }
        a.g[b * n + j] = s - f;
      }
    // the torque rows: M on the diagonal blocks, the same bounds on every block (ConstrainedMPC._bounds)
    for (int b = 0; b < nb; ++b)
      for (int i = 0; i < n; ++i)
      {
        double * row = a.C + static_cast<int64_t>(b * n + i) * nz + b * n;
        for (int j = 0; j < n; ++j)
          row[j] = M(i, j);
        a.lo[b * n + i] = ((a.tau_min[i] - a.nle[i]) + a.backoff);
        a.hi[b * n + i] = ((a.tau_max[i] - a.nle[i]) - a.backoff);
      }
    for (int kind = 0; kind < a.n_kinds; ++kind)
      for (int b = 0; b < nb; ++b)
        for (int j = 0; j < n; ++j)
        {
          const int row = nz * (kind + 1) + b * n + j;
          const double s = a.S_scale[nz * kind + b * n + j];
          double lo, hi;
          if (a.kinds[kind] == 0)
            lo = -a.v_max[j] - a.v[j], hi = a.v_max[j] - a.v[j];
          else
          {
            const double free = a.q[j] + a.t_end[b] * a.v[j];
            lo = a.q_min[j] - free, hi = a.q_max[j] - free;
          }
          a.lo[row] = lo * s, a.hi[row] = hi * s;
        }
    if (a.n_viable > 0)
      cmpc::brake_rows(a);
    // the unconstrained minimiser and its test: the torque rows strictly, the others within eps
    for (int i = 0; i < nz; ++i)
    {
      const double * Hi = a.H_inv + static_cast<int64_t>(i) * nz;
      double s = 0.0;
      for (int k = 0; k < nz; ++k)
        s += Hi[k] * a.g[k];
      a.x[i] = -s;
    }
    bool ok = true;
    for (int i = 0; i < nz && ok; ++i)
    {
      const double * row = a.C + static_cast<int64_t>(i) * nz;
      const int b0 = (i / n) * n;
      double cx = 0.0;
      for (int j = 0; j < n; ++j)
        cx += row[b0 + j] * a.x[b0 + j];
      ok = cx >= a.lo[i] && cx <= a.hi[i];
    }
    a.status = ok && cmpc::state_rows_ok(a) ? 0 : 1;
    if (ok)
      cmpc::torque(r, a);
    return a.status;
  }

  inline int cmpc_state_rows_ok(const CmpcStepArgs & a)
  {
    return cmpc::state_rows_ok(a) ? 1 : 0;
  }

  inline void cmpc_torque(CmpcStepArgs & a)
  {
    cmpc::torque(*static_cast<Robot *>(a.robot), a);
  }
} // namespace mmpc
