// The general loop's step in one call (mmpc.sim.native_general): after the controller's Python call, the plant's
// integration step, the recording row and the divergence test of mmpc.sim.closed_loop._general, for an arm
// (ArmPlant: q̈ = ABA(q, v, tau), w = v) or a differential-drive base (DiffDriveModel.native_step's arithmetic).
// Included once, by kernel.cpp.

#pragma once

#include "base_step.hpp"
#include "robot.hpp"

#include <pinocchio/algorithm/joint-configuration.hpp>

#include <cstdint>

namespace mmpc
{
  // The state lives in rows of Q (nq) and W (nw): the step at row r reads Q[r], W[r] and writes Q[r + 1],
  // W[r + 1] (the next state), then advances r and i. When i % rec_every == 0 it writes the recording row k
  // (q, w when rec_q/rec_w are not NULL: NULL when Q, W are the recording itself; a, tau always) and advances k.
  struct PlantStepArgs
  {
    void * robot;     // the plant's copy (an arm), or the base's whole model (a base: S != NULL)
    double * S;       // base: nv x m selection-matrix buffer (BaseStepArgs.S); NULL: an arm
    const double * u; // base: BaseStepArgs.u
    int32_t m;        // nw: an arm's nv, a base's n_eta
    int32_t yaw_q;    // base: BaseStepArgs.yaw_q
    int32_t stages;   // 1: semi-implicit Euler, 4: RK4
    int32_t rec_every;
    double dt;
    double max_speed;
    double * Q;
    double * W;
    int64_t r; // in/out: the current row of Q, W
    int64_t i; // in/out: the current step
    int64_t k; // in/out: the next recording row
    const double * tau;
    double * rec_q;
    double * rec_w;
    double * rec_a;
    double * rec_tau;
  };

  // One step of mmpc.sim.integrators' rk4 / semi_implicit_euler on an arm's rates (w = v, dq = w, tangent the
  // identity), configurations advanced with Pinocchio's integrate; ABA as pin.aba bit for bit (shared_pass.hpp).
  inline void arm_step(Robot & r, int stages, double dt, const CMap & q, const CMap & w, const CMap & tau, Map & qn,
    Map & wn, VectorXd & dw1)
  {
    const int nq = r.model.nq, nv = r.model.nv;
    VectorXd qv(q), dv(nv), out(nq);
    auto integrate = [&](const VectorXd & d, VectorXd & o) {
      pinocchio::integrate<double, 0, pinocchio::JointCollectionDefaultTpl, VectorXd, VectorXd, VectorXd>(
        r.model, qv, d, o);
    };
    dw1 = aba_lean(r, q, w, tau);
    if (stages == 1)
    { // semi_implicit_euler: w+ = w + dt dw, q+ = q ⊕ dt w+
      wn = w + dt * dw1;
      dv = dt * wn;
      integrate(dv, out);
      qn = out;
      return;
    }
    // rk4: stage j at (q ⊕ c dt dq_{j-1}, w + c dt dw_{j-1}), dq_j = w_j
    const double h2 = 0.5 * dt, s = dt / 6.0;
    VectorXd qs(nq), w2(nv), w3(nv), w4(nv), dw2(nv), dw3(nv), dw4(nv);
    dv = h2 * w;
    integrate(dv, qs);
    w2 = w + h2 * dw1;
    dw2 = aba_lean(r, qs, w2, tau);
    dv = h2 * w2;
    integrate(dv, qs);
    w3 = w + h2 * dw2;
    dw3 = aba_lean(r, qs, w3, tau);
    dv = dt * w3;
    integrate(dv, qs);
    w4 = w + dt * dw3;
    dw4 = aba_lean(r, qs, w4, tau);
    dv = s * (((w + 2.0 * w2) + 2.0 * w3) + w4);
    integrate(dv, out);
    qn = out;
    wn = w + s * (((dw1 + 2.0 * dw2) + 2.0 * dw3) + dw4);
  }

  // Returns 0; 1: the next state diverged (|w| > max_speed or NaN/inf; it is in row r + 1, r and i not
  // advanced, the recording row written); 2: a base's M_bar is not positive definite; 3: tau is not finite
  // (nothing done).
  inline int plant_step(PlantStepArgs * a)
  {
    Robot & rb = *static_cast<Robot *>(a->robot);
    const int nq = rb.model.nq, m = a->m;
    const CMap tau(a->tau, m);
    if (!tau.allFinite())
      return 3;
    double * q = a->Q + a->r * nq;
    double * w = a->W + a->r * m;
    double * qn = q + nq;
    double * wn = w + m;
    VectorXd dw(m);
    if (a->S)
    {
      if (base_step_core(rb, a->S, a->u, m, a->yaw_q, a->stages, a->dt, q, w, a->tau, qn, wn, dw.data()) != 0)
        return 2;
    }
    else
    {
      Map qn_m(qn, nq), wn_m(wn, m);
      arm_step(rb, a->stages, a->dt, CMap(q, nq), CMap(w, m), tau, qn_m, wn_m, dw);
    }
    if (a->i % a->rec_every == 0)
    {
      const int64_t k = a->k;
      if (a->rec_q)
      {
        Map(a->rec_q + k * nq, nq) = CMap(q, nq);
        Map(a->rec_w + k * m, m) = CMap(w, m);
      }
      Map(a->rec_a + k * m, m) = dw;
      Map(a->rec_tau + k * m, m) = tau;
      a->k = k + 1;
    }
    const CMap wnext(wn, m), qnext(qn, nq);
    if (!(wnext.cwiseAbs().maxCoeff<Eigen::PropagateNaN>() <= a->max_speed) || !qnext.allFinite())
      return 1;
    ++a->r;
    ++a->i;
    return 0;
  }
} // namespace mmpc

extern "C" {

int mmpc_plant_step(mmpc::PlantStepArgs * a)
{
  return mmpc::plant_step(a);
}

} // extern "C"
