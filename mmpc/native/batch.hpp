// The batched closed loop's common case in C++ (mmpc.sim.batch.simulate_batch): B candidates of one arm on a
// set point, computed torque on the plant's own model (ABA(RNEA(a_cmd)) = a_cmd exactly: the exact-identity
// shortcut), a command at every step, no torque limit, semi-implicit Euler or RK4. Included once, by kernel.cpp.
//
// Candidate by candidate (each one's arithmetic depends only on its own data), it does what mmpc.sim.batch._Loop
// does, operation for operation: e = goal - q, ed = -v, a_cmd = kp e + kd ed, tau = RNEA(q, v, a_cmd), the state
// update, the divergence freeze, and the metric accumulators reduced per block of `block` samples in _Loop.flush's
// order (cumulative sums: along the sample axis from the block's first sample, a sample's tau^T tau left to right;
// NaN passed on by min and max), RK4's later stages on the WORLD-convention ABA that pin.abaInParallel runs. Its results equal
// the Python loop's bit for bit (tests/test_native.py).

#pragma once

#include "robot.hpp"

#include <cmath>
#include <cstdint>
#include <limits>

namespace mmpc
{
  struct BatchArgs
  {
    void * robot;
    int64_t batch;
    int64_t n_steps;
    int32_t stages; // 1: semi-implicit Euler, 4: RK4
    int32_t block;
    double dt;
    double max_speed;
    double * q; // (B, n) in: initial state, out: final state
    double * v;
    double * kp; // (B, n), zeroed for a candidate that diverges
    double * kd;
    const double * goal; // (n)
    const double * tol;  // (B, n) settling band
    const double * ndir; // (B, n) -sign(goal - q0)
    double * sum_e2;     // (B, n) accumulators, initialised by the caller
    double * sum_ed2;
    int64_t * last_out;
    double * beyond;
    double * tau_min;
    double * tau_max;
    double * power_sum; // (B)
    double * p_first;
    double * p_last;
    uint8_t * diverged;
    double * t_div;
  };

  // min / max that pass a NaN on, as np.minimum / np.maximum do
  inline double nan_min(double a, double b)
  {
    return (b < a || std::isnan(b)) ? b : a;
  }

  inline double nan_max(double a, double b)
  {
    return (b > a || std::isnan(b)) ? b : a;
  }

  // tau^T tau summed left to right, as mmpc.sim.batch._Loop.flush sums it (a cumulative sum)
  inline double power_of(const VectorXd & tau)
  {
    double p = tau[0] * tau[0];
    for (Eigen::Index j = 1; j < tau.size(); ++j)
      p += tau[j] * tau[j];
    return p;
  }

  inline void batch_setpoint(BatchArgs * A)
  {
    Robot & r = *static_cast<Robot *>(A->robot);
    const int n = r.model.nv;
    const double dt = A->dt, h2 = 0.5 * dt, s6 = dt / 6.0;
    const CMap goal(A->goal, n);
    VectorXd q(n), v(n), e(n), ed(n), a(n), tmp(n), tau(n), qn(n), vn(n);
    VectorXd q2(n), v2(n), q3(n), v3(n), q4(n), v4(n), a2(n), a3(n), a4(n);
    VectorXd blk_e2(n), blk_ed2(n);
    for (int64_t b = 0; b < A->batch; ++b)
    {
      const int64_t o = b * n;
      q = CMap(A->q + o, n);
      v = CMap(A->v + o, n);
      Map kp(A->kp + o, n), kd(A->kd + o, n);
      const CMap tol(A->tol + o, n), ndir(A->ndir + o, n);
      Map sum_e2(A->sum_e2 + o, n), sum_ed2(A->sum_ed2 + o, n), beyond(A->beyond + o, n);
      Map tau_min(A->tau_min + o, n), tau_max(A->tau_max + o, n);
      int64_t * last_out = A->last_out + o;
      double blk_p = 0.0;
      int64_t k0 = 0;
      for (int64_t i = 0; i <= A->n_steps; ++i)
      {
        e = goal - q;
        ed = -v;
        a = kp.cwiseProduct(e);
        tmp = kd.cwiseProduct(ed);
        a = a + tmp;
        tau = rnea(r, q, v, a);
        // the sample into the block (numpy: E, ED, TB rows; reduced in flush)
        const double p = power_of(tau);
        if (i == k0)
        {
          blk_e2 = e.cwiseProduct(e);
          blk_ed2 = ed.cwiseProduct(ed);
          blk_p = p;
        }
        else
        {
          blk_e2 += e.cwiseProduct(e);
          blk_ed2 += ed.cwiseProduct(ed);
          blk_p += p;
        }
        if (i == 0)
          A->p_first[b] = p;
        for (int j = 0; j < n; ++j)
        {
          if (std::abs(e[j]) > tol[j])
            last_out[j] = i;
          beyond[j] = nan_max(beyond[j], e[j] * ndir[j]);
          tau_min[j] = nan_min(tau_min[j], tau[j]);
          tau_max[j] = nan_max(tau_max[j], tau[j]);
        }
        if (i - k0 + 1 == A->block || i == A->n_steps)
        { // flush: the block's sums into the accumulators
          sum_e2 += blk_e2;
          sum_ed2 += blk_ed2;
          A->power_sum[b] += blk_p;
          A->p_last[b] = p;
          k0 = i + 1;
        }
        if (i == A->n_steps)
          break;
        if (A->stages == 1)
        { // semi-implicit Euler on q'' = a_cmd
          vn = dt * a + v;
          qn = dt * vn + q;
        }
        else
        { // RK4: stage 1 is a_cmd itself, the others ABA under the held torque (WORLD, as pin.abaInParallel)
          q2 = q + h2 * v;
          v2 = v + h2 * a;
          a2 = aba_world(r, q2, v2, tau);
          q3 = q + h2 * v2;
          v3 = v + h2 * a2;
          a3 = aba_world(r, q3, v3, tau);
          q4 = q + dt * v3;
          v4 = v + dt * a3;
          a4 = aba_world(r, q4, v4, tau);
          qn = (((v + 2.0 * v2) + 2.0 * v3) + v4) * s6 + q;
          vn = (((a + 2.0 * a2) + 2.0 * a3) + a4) * s6 + v;
        }
        if (!(vn.cwiseAbs().maxCoeff<Eigen::PropagateNaN>() <= A->max_speed) || !qn.allFinite())
        { // mmpc.sim.batch._Loop.freeze: parked at rest, gains zero
          if (!A->diverged[b])
            A->t_div[b] = static_cast<double>(i + 1) * dt;
          A->diverged[b] = 1;
          qn = q;
          vn.setZero();
          kp.setZero();
          kd.setZero();
        }
        q = qn;
        v = vn;
      }
      Map(A->q + o, n) = q;
      Map(A->v + o, n) = v;
    }
  }
} // namespace mmpc

extern "C" {

void mmpc_batch_setpoint(mmpc::BatchArgs * a)
{
  mmpc::batch_setpoint(a);
}

} // extern "C"
