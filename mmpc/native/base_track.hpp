// The base's tracking loop in C++ (mmpc.sim.native_base): the I/O linearization of a differential drive about a
// point C in closed form (mmpc.base.diff_drive_output), an outer PD/predictive law on C's straight-line reference
// (mmpc.control.base_tracking.IOTracking, mmpc.plan.StraightLine), the torques by one RNEA (DiffDriveModel.
// inverse_dynamics), the plant's step (base_step_core), the recording and the divergence test. Every operation is
// the Python one in its order; the products with S go through the BLAS numpy itself calls (its cblas_dgemv,
// handed over as a function pointer), so the numbers are the Python loop's bit for bit. Included once, by kernel.cpp.

#pragma once

#include "base_step.hpp"
#include "mm_robust.hpp"
#include "robot.hpp"

#include <cmath>
#include <cstdint>

namespace mmpc
{
  struct BaseTrackArgs
  {
    void * plant;     // the plant's copy
    double * S;       // the plant's S buffer (BaseStepArgs.S)
    const double * u; // the plant's u
    int32_t m;        // n_eta (= 2: a bare base)
    int32_t yaw_q;
    int32_t stages;
    int32_t rec_every;
    int32_t every; // control every `every` steps
    int32_t feedforward;
    int32_t quintic; // the reference's profile: 0 linear, 1 quintic
    int32_t c_yaw_q; // the controller model's yaw index in q
    void * ctrl;     // the controller's model (its DiffDriveModel's robot)
    double * cS;     // the controller's S buffer (nv_c x m, constant entries set; rows 0-1 written here)
    const double * cu;
    // v_of0, v_of1, w0, w1 (unicycle_velocity), x_ca, y_ca, px, py (C from O), sr, sl, R, L (wheel_rates)
    const double * geo;
    const double * kp;  // 2
    const double * kd;  // 2
    const double * ff;  // 2
    const double * ref; // start (2), goal (2), duration
    void * gemv;
    double dt;
    double max_speed;
    int64_t i0;
    int64_t n_steps;
    int64_t k;   // in/out: next recording row
    int64_t bad; // out: -1, or the step whose next state diverged
    int32_t status; // out: 0; 2 M_bar not positive definite; 3 a torque not finite (at step `bad`)
    int32_t pad;
    double * q;   // in/out
    double * eta; // in/out
    double * tau; // in/out: held torque
    double * y;   // in/out: the controller's outputs (2 each)
    double * y_ref;
    double * v_ref;
    double * a_cmd;
    double * rec_t;
    double * rec_q;
    double * rec_w;
    double * rec_a;
    double * rec_tau;
    double * rec_y;
    double * rec_y_ref;
    double * rec_v_ref;
    double * rec_a_cmd;
    // the recorded outputs (the base controller's own above, or a mobile manipulator's: n_out wide)
    int32_t n_out;
    int32_t mc; // the base controller's n_eta (2)
    double * o_y;
    double * o_y_ref;
    double * o_v_ref;
    double * o_a_cmd;
    int16_t * rec_phase;
    // a mobile manipulator (n_arm > 0; MobileManipulatorController, decoupled, two phases)
    int32_t n_arm;
    int32_t phase;        // in/out: 0 base phase, 1 arm phase (recorded)
    int32_t n_map;        // q entries copied into the base model's q
    int32_t coupled;      // 1: one computed torque of the whole robot (the controller's model is the robot, arm null)
    double t_stop;        // phase 0: the phase test runs at the control instants with t >= t_stop (the reference's end)
    void * arm;           // the arm's model on a locked base (decoupled; null when coupled)
    const int32_t * arm_q;   // n_arm
    const int32_t * map_src; // n_map: q_base[map_dst[j]] = q[map_src[j]]
    const int32_t * map_dst;
    double * q_base;      // the base model's q (its other entries as the controller keeps them)
    const double * arm_kp;
    const double * arm_kd;
    const double * arm_ff;
    const double * arm_goal;
    // the phase test of MobileManipulatorController._maybe_switch (phase 0, control instants with t >= t_stop):
    // C's goal (2), position_tol, speed_tol, dwell; the switch returns status 4 at that step, not taken
    const double * sw;
    void * ddot;         // cblas_ddot (64-bit integers): np.linalg.norm(x) is sqrt(0.0 + ddot(x, x))
    double within_since; // in/out: when the tolerances began to hold (the controller's _within_since), NaN: None
    // the robust laws (mm_robust.hpp: RobustMobileManipulatorController, IntegralIOTracking) and the simulator's
    // saturation (sim.tau_limit)
    RobustArgs rb;
  };

  // cblas_ddot with 64-bit integers (scipy_cblas_ddot64_)
  using Ddot = double (*)(int64_t, const double *, int64_t, const double *, int64_t);

  // reference.sample(t) of a straight line (ClampedReference.sample, StraightLine._at): ref = start (2), goal (2),
  // duration; quintic: the quintic profile, else linear.
  inline void line_sample(const double * r, bool quintic, double t, double * pos, double * vel, double * acc)
  {
    const double T = r[4];
    if (t < 0.0 || t > T)
    {
      for (int j = 0; j < 2; ++j)
      {
        pos[j] = t < 0.0 ? r[j] : r[2 + j];
        vel[j] = 0.0;
        acc[j] = 0.0;
      }
    }
    else
    {
      const double tau_ = t / T;
      if (!quintic)
        for (int j = 0; j < 2; ++j)
        {
          const double delta = r[2 + j] - r[j];
          pos[j] = r[j] + tau_ * delta;
          vel[j] = delta / T;
          acc[j] = 0.0;
        }
      else
      {
        const double s = std::pow(tau_, 3.0) * (10.0 - 15.0 * tau_ + 6.0 * std::pow(tau_, 2.0));
        const double ds = 30.0 * std::pow(tau_, 2.0) * std::pow(1.0 - tau_, 2.0) / T;
        const double dds = 60.0 * tau_ * (1.0 - tau_) * (1.0 - 2.0 * tau_) / std::pow(T, 2.0);
        for (int j = 0; j < 2; ++j)
        {
          const double delta = r[2 + j] - r[j];
          pos[j] = r[j] + s * delta;
          vel[j] = ds * delta;
          acc[j] = dds * delta;
        }
      }
    }
  }

  // C's position (io.output) and velocity (io.output_velocity: DiffDrivePointOutput._body, unicycle_velocity) from
  // the base's (x, y), yaw (c, sn = cos, sin) and wheel rates (er, el); bx, by, thd: the body terms.
  inline void point_output(const double * g, double x, double y, double c, double sn, double er, double el,
    double * y_out, double * yd, double & bx, double & by, double & thd)
  {
    const double rx = c * g[6] - sn * g[7], ry = sn * g[6] + c * g[7];
    y_out[0] = x + rx;
    y_out[1] = y + ry;
    const double fwd = g[0] * er + g[1] * el;
    thd = g[2] * er + g[3] * el;
    bx = fwd - thd * g[5];
    by = thd * g[4];
    yd[0] = c * bx - sn * by;
    yd[1] = sn * bx + c * by;
  }

  // The law and the closed-form I/O linearization of C (IOTracking.__call__ past the reference): C's position y
  // from the base's (x, y) and yaw (c, sn = cos, sin), the law's a_cmd (np.add(kp e + kd e_dot, ff a_ref)) and the
  // wheel accelerations u (DiffDrivePointOutput.wheel_inputs, DiffDriveModel.wheel_rates). g: BaseTrackArgs.geo.
  inline void io_law(const double * g, const double * kp, const double * kd, const double * ff, bool feedforward,
    double x, double y, double c, double sn, double er, double el, const double * pos, const double * vel,
    const double * acc, double * y_out, double * a_cmd, double * u, RobustArgs * rb = nullptr, double t = 0.0)
  {
    double bx, by, thd, yd[2];
    point_output(g, x, y, c, sn, er, el, y_out, yd, bx, by, thd);
    const double yd0 = yd[0], yd1 = yd[1];
    for (int j = 0; j < 2; ++j)
    {
      const double e = pos[j] - y_out[j];
      const double ed = feedforward ? vel[j] - (j ? yd1 : yd0) : -(j ? yd1 : yd0);
      const double aref = feedforward ? acc[j] : 0.0;
      a_cmd[j] = (kp[j] * e + kd[j] * ed) + ff[j] * aref;
    }
    if (rb)
      integral_step(*rb, t, y_out, pos, a_cmd); // IntegralIOTracking: a_cmd += ki z
    const double wx = a_cmd[0] + thd * (sn * bx + c * by);
    const double wy = a_cmd[1] - thd * (c * bx - sn * by);
    const double qx = c * wx + sn * wy, qy = -sn * wx + c * wy;
    const double thdd = qy / g[4];
    const double fw = qx + g[5] * thdd;
    u[0] = g[8] * (fw + g[11] * thdd) / g[10];
    u[1] = g[9] * (fw - g[11] * thdd) / g[10];
  }

  // One call of IOTracking at t: the outputs into a->y .. a->a_cmd, the torques into tau (mc). joint_acc: the other
  // joints' accelerations u[2:] (IOLinearization.wheel_torques's joint_acc, mc - 2 of them), or null (a bare base).
  inline void base_track_control(BaseTrackArgs * a, Robot & C, double t, const double * q, const double * eta,
    double * tau, const double * joint_acc = nullptr)
  {
    const Gemv gemv = reinterpret_cast<Gemv>(a->gemv);
    const int m = a->mc, nvc = C.model.nv;
    double pos[2], vel[2], acc[2];
    line_sample(a->ref, a->quintic != 0, t, pos, vel, acc);
    const double th = q[a->c_yaw_q], c = std::cos(th), sn = std::sin(th);
    for (int j = 0; j < 2; ++j)
    {
      a->y_ref[j] = pos[j];
      a->v_ref[j] = vel[j];
    }
    VectorXd u = VectorXd::Zero(m);
    io_law(a->geo, a->kp, a->kd, a->ff, a->feedforward != 0, q[0], q[1], c, sn, eta[0], eta[1], pos, vel, acc, a->y,
      a->a_cmd, u.data(), a->rb.integral ? &a->rb : nullptr, t);
    if (joint_acc)
      for (int j = 2; j < m; ++j)
        u[j] = joint_acc[j - 2];
    // inverse_dynamics: S filled at q, v = S eta, acc = S u (+ Sdot eta), tau = S^T RNEA(q, v, acc)
    const double * cu = a->cu;
    double * S = a->cS;
    S[0] = c * cu[0] - sn * cu[1];
    S[m] = sn * cu[0] + c * cu[1];
    S[1] = c * cu[2] - sn * cu[3];
    S[m + 1] = sn * cu[2] + c * cu[3];
    VectorXd v(nvc), ac(nvc);
    gemv(101, 111, nvc, m, 1.0, S, m, eta, 1, 0.0, v.data(), 1);
    gemv(101, 111, nvc, m, 1.0, S, m, u.data(), 1, 0.0, ac.data(), 1);
    ac[0] -= v[2] * v[1];
    ac[1] += v[2] * v[0];
    const VectorXd & h = rnea(C, CMap(q, C.model.nq), v, ac);
    gemv(101, 112, nvc, m, 1.0, S, m, h.data(), 1, 0.0, tau, 1);
  }

  // MobileManipulatorController._base_q: the plant's q itself (coupled), else its entries mapped into the base model's.
  inline const double * base_q(BaseTrackArgs * a)
  {
    if (a->coupled)
      return a->q;
    for (int j = 0; j < a->n_map; ++j)
      a->q_base[a->map_dst[j]] = a->q[a->map_src[j]];
    return a->q_base;
  }

  // One call of MobileManipulatorController past its phase test: the arm's PD law, then (decoupled) RNEA on the arm's
  // model and the base's IOTracking on the base model's q, or (coupled) the whole robot's IOTracking with the arm's
  // accelerations as u[2:] (IOTracking.wheel_torques(t, q, eta, a_arm): one RNEA); the outputs.
  inline void mm_control(BaseTrackArgs * a, Robot & C, double t)
  {
    const int na = a->n_arm;
    VectorXd qa(na), va(na), aa(na);
    for (int j = 0; j < na; ++j)
    {
      qa[j] = a->q[a->arm_q[j]];
      va[j] = a->eta[2 + j];
      const double e = a->arm_goal[j] - qa[j], ed = -va[j];
      aa[j] = (a->arm_kp[j] * e + a->arm_kd[j] * ed) + a->arm_ff[j] * 0.0;
    }
    if (a->rb.n_obs) // RobustMobileManipulatorController: the observer first
      obs_update(a->rb, reinterpret_cast<Gemv>(a->gemv), t, qa, a->eta + 2);
    if (a->coupled)
      base_track_control(a, C, t, a->q, a->eta, a->tau, aa.data());
    else
    {
      Robot & A = *static_cast<Robot *>(a->arm);
      base_track_control(a, C, t, base_q(a), a->eta, a->tau);
      Map(a->tau + 2, na) = rnea(A, qa, va, aa);
    }
    if (a->rb.n_obs || a->rb.tau_limit)
      robust_finish(a->rb, a->tau, 2 + na);
    for (int j = 0; j < 2; ++j)
    {
      a->o_y[j] = a->y[j];
      a->o_y_ref[j] = a->y_ref[j];
      a->o_v_ref[j] = a->v_ref[j];
      a->o_a_cmd[j] = a->a_cmd[j];
    }
    for (int j = 0; j < na; ++j)
    {
      a->o_y[2 + j] = qa[j];
      a->o_y_ref[2 + j] = a->arm_goal[j];
      a->o_v_ref[2 + j] = 0.0;
      a->o_a_cmd[2 + j] = aa[j];
    }
  }

  // MobileManipulatorController._maybe_switch at a control instant t >= t_stop of phase 0, on the base model's q
  // (mapped from the plant's; the plant's own when coupled) and the drive rates: err = |C - goal|, speed = |C's
  // velocity| (np.linalg.norm, through numpy's own ddot), SwitchCondition.is_met, the dwell. Returns whether the controller switches at t (the switch
  // itself, the arm's goal re-planned by IK from the actual pose, is the controller's: status 4).
  inline bool mm_switches(BaseTrackArgs * a, double t)
  {
    const double * qb = base_q(a);
    const double th = qb[a->c_yaw_q], c = std::cos(th), sn = std::sin(th);
    double y[2], yd[2], bx, by, thd;
    point_output(a->geo, qb[0], qb[1], c, sn, a->eta[0], a->eta[1], y, yd, bx, by, thd);
    const Ddot ddot = reinterpret_cast<Ddot>(a->ddot);
    const double e[2] = {y[0] - a->sw[0], y[1] - a->sw[1]};
    const double err = std::sqrt(0.0 + ddot(2, e, 1, e, 1));
    const double speed = std::sqrt(0.0 + ddot(2, yd, 1, yd, 1));
    if (!(err <= a->sw[2] && speed <= a->sw[3]))
    {
      a->within_since = NAN;
      return false;
    }
    if (std::isnan(a->within_since))
      a->within_since = t;
    return t - a->within_since >= a->sw[4];
  }

  // The loop of mmpc.sim.closed_loop._general for this controller and plant: returns the steps taken.
  inline int64_t base_track_run(BaseTrackArgs * a)
  {
    Robot & P = *static_cast<Robot *>(a->plant);
    Robot & C = *static_cast<Robot *>(a->ctrl);
    const int nq = P.model.nq, m = a->m;
    const double dt = a->dt;
    VectorXd qn(nq), wn(m), dw(m);
    a->bad = -1;
    a->status = 0;
    int64_t k = a->k, done = 0;
    for (int64_t i = a->i0; i < a->i0 + a->n_steps; ++i)
    {
      if (i % a->every == 0)
      {
        const double t = static_cast<double>(i) * dt;
        if (a->n_arm == 0)
          base_track_control(a, C, t, a->q, a->eta, a->tau);
        else
        {
          if (a->phase == 0 && !(t < a->t_stop) && mm_switches(a, t))
          {
            a->bad = i;
            a->status = 4; // the switch: the controller's call at this step re-plans the arm's goal
            break;
          }
          mm_control(a, C, t);
        }
        if (!CMap(a->tau, m).allFinite())
        {
          a->bad = i;
          a->status = 3;
          break;
        }
        if (a->rb.sim_limit) // the simulator's saturation of the (checked) command
          saturate(a->tau, a->rb.sim_limit, m);
      }
      if (base_step_core(P, a->S, a->u, m, a->yaw_q, a->stages, dt, a->q, a->eta, a->tau, qn.data(), wn.data(),
            dw.data()) != 0)
      {
        a->bad = i;
        a->status = 2;
        break;
      }
      if (i % a->rec_every == 0)
      {
        a->rec_t[k] = static_cast<double>(i) * dt;
        Map(a->rec_q + k * nq, nq) = CMap(a->q, nq);
        Map(a->rec_w + k * m, m) = CMap(a->eta, m);
        Map(a->rec_a + k * m, m) = dw;
        Map(a->rec_tau + k * m, m) = CMap(a->tau, m);
        const int no = a->n_out;
        for (int j = 0; j < no; ++j)
        {
          a->rec_y[k * no + j] = a->o_y[j];
          a->rec_y_ref[k * no + j] = a->o_y_ref[j];
          a->rec_v_ref[k * no + j] = a->o_v_ref[j];
          a->rec_a_cmd[k * no + j] = a->o_a_cmd[j];
        }
        if (a->rec_phase)
          a->rec_phase[k] = static_cast<int16_t>(a->phase);
        ++k;
      }
      Map(a->q, nq) = qn;
      Map(a->eta, m) = wn;
      ++done;
      if (!(wn.cwiseAbs().maxCoeff<Eigen::PropagateNaN>() <= a->max_speed) || !qn.allFinite())
      {
        a->bad = i;
        break;
      }
    }
    a->k = k;
    return done;
  }
} // namespace mmpc

extern "C" {

int64_t mmpc_base_track_run(mmpc::BaseTrackArgs * a)
{
  return mmpc::base_track_run(a);
}

} // extern "C"
