// A batch of base tracking runs in closed form (mmpc.sim.base_batch): for each candidate's gains, the built-in
// base controller (base_track.hpp's arithmetic: the straight-line reference, the closed-form I/O linearization of C,
// the PD/predictive law) with the torques tau = M_bar u + V_bar(eta), and the plant's rates etadot = M_bar^-1 (tau -
// V_bar(eta)), both from the closed form of a bare differential drive (mmpc.base.diff_drive_closed_form: constant
// M_bar, V_bar = J^T b(J eta)), RK4 or semi-implicit Euler on (x, y, yaw, eta). The wheel angles are not
// integrated: nothing the metrics read depends on them. Per candidate the tuner's metrics (mmpc.app.base_tune.
// candidate_metrics): sum of e^2 and edot^2 over the samples, the wheel torques' extrema, the tracking settling time
// per output of C over the moving window, the final error. Included once, by kernel.cpp.

#pragma once

#include "base_track.hpp"

#include <cmath>
#include <cstdint>
#include <limits>
#include <vector>

namespace mmpc
{
  struct BaseBatchArgs
  {
    int64_t batch;
    int64_t n_steps;
    int32_t stages;
    int32_t every;     // control every `every` steps
    int32_t rec_every; // a sample every `rec_every` steps (and at the end)
    int32_t feedforward;
    int32_t quintic;
    int32_t relative; // the settling band: 1 band x the peak error, 0 band metres
    double dt;
    double max_speed;
    double t_move; // the reference's duration: the moving window is t < t_move
    double band;
    const double * geo;   // base_track.hpp's 12 values
    const double * ff;    // 2
    const double * ref;   // start (2), goal (2), duration
    const double * plant; // ClosedFormDynamics.constants(): ux0 uy0 ux1 uy1 w0 w1 m cx cy I_O M00 M01 M10 M11
    const double * ctrl;  // the controller model's constants
    const double * x0;    // x, y, yaw, eta_R, eta_L
    const double * kp;    // batch x 2
    const double * kd;    // batch x 2
    // out, per candidate
    double * sum_e2;
    double * sum_ed2;
    double * tau_max; // batch x 2
    double * tau_min; // batch x 2
    double * settling; // batch x 2, NaN: not settled
    double * final_error; // batch x 2
    double * window_end;
    int32_t * diverged;
  };

  // V_bar(eta) = J^T b(J eta) (diff_drive_closed_form.ClosedFormDynamics.V_bar)
  inline void cf_vbar(const double * k, double e0, double e1, double * out)
  {
    const double vx = k[0] * e0 + k[2] * e1, vy = k[1] * e0 + k[3] * e1, w = k[4] * e0 + k[5] * e1;
    const double m = k[6], cx = k[7], cy = k[8];
    const double px = m * vx - m * cy * w, py = m * vy + m * cx * w; // p = M_b xi (p_theta is not needed)
    const double bx = -w * py, by = w * px, bt = vx * py - vy * px;
    out[0] = k[0] * bx + k[1] * by + k[4] * bt;
    out[1] = k[2] * bx + k[3] * by + k[5] * bt;
  }

  struct CfState
  {
    double x, y, th, e0, e1;
  };

  // The plant's rates at s under tau: (xdot, ydot, thetadot, etadot)
  inline void cf_rates(const double * k, const CfState & s, const double * tau, CfState & d)
  {
    const double c = std::cos(s.th), sn = std::sin(s.th);
    const double ux = k[0] * s.e0 + k[2] * s.e1, uy = k[1] * s.e0 + k[3] * s.e1;
    d.x = c * ux - sn * uy;
    d.y = sn * ux + c * uy;
    d.th = k[4] * s.e0 + k[5] * s.e1;
    double vb[2];
    cf_vbar(k, s.e0, s.e1, vb);
    const double r0 = tau[0] - vb[0], r1 = tau[1] - vb[1];
    const double a = k[10], b = k[11], cc = k[12], dd = k[13], det = a * dd - b * cc;
    d.e0 = (dd * r0 - b * r1) / det;
    d.e1 = (a * r1 - cc * r0) / det;
  }

  // One candidate's run; returns false when it diverged.
  inline bool base_batch_one(const BaseBatchArgs * a, int64_t b, std::vector<double> & err)
  {
    const double * g = a->geo;
    const double * r = a->ref;
    const double * kc = a->ctrl;
    const double * kp = a->kp + 2 * b;
    const double * kd = a->kd + 2 * b;
    const double dt = a->dt;
    const int64_t n = a->n_steps;
    CfState s{a->x0[0], a->x0[1], a->x0[2], a->x0[3], a->x0[4]};
    double tau[2] = {0.0, 0.0}, yv[2] = {0.0, 0.0}, yr[2] = {0.0, 0.0}, vr[2] = {0.0, 0.0};
    double se2 = 0.0, sed2 = 0.0;
    double tmax[2] = {-INFINITY, -INFINITY}, tmin[2] = {INFINITY, INFINITY};
    int64_t n_samples = 0, n_moving = 0;
    double t_last_moving = 0.0;
    auto control = [&](double t) { // base_track_control with the closed-form torques
      double pos[2], vel[2], acc[2], ac[2], u[2];
      line_sample(r, a->quintic != 0, t, pos, vel, acc);
      const double c = std::cos(s.th), sn = std::sin(s.th);
      for (int j = 0; j < 2; ++j)
      {
        yr[j] = pos[j];
        vr[j] = vel[j];
      }
      io_law(g, kp, kd, a->ff, a->feedforward != 0, s.x, s.y, c, sn, s.e0, s.e1, pos, vel, acc, yv, ac, u);
      double vb[2];
      cf_vbar(kc, s.e0, s.e1, vb);
      tau[0] = (kc[10] * u[0] + kc[11] * u[1]) + vb[0];
      tau[1] = (kc[12] * u[0] + kc[13] * u[1]) + vb[1];
    };
    auto sample = [&](int64_t i) {
      const double t = static_cast<double>(i) * dt;
      const double c = std::cos(s.th), sn = std::sin(s.th);
      const double fwd = g[0] * s.e0 + g[1] * s.e1, thd = g[2] * s.e0 + g[3] * s.e1;
      const double bx = fwd - thd * g[5], by = thd * g[4];
      const double yd[2] = {c * bx - sn * by, sn * bx + c * by};
      for (int j = 0; j < 2; ++j)
      {
        const double e = yr[j] - yv[j], ed = vr[j] - yd[j];
        se2 += e * e;
        sed2 += ed * ed;
        err[2 * n_samples + j] = std::fabs(e);
        tmax[j] = std::fmax(tmax[j], tau[j]);
        tmin[j] = std::fmin(tmin[j], tau[j]);
      }
      if (t < a->t_move)
      {
        ++n_moving;
        t_last_moving = t;
      }
      ++n_samples;
    };
    for (int64_t i = 0; i < n; ++i)
    {
      if (i % a->every == 0)
        control(static_cast<double>(i) * dt);
      if (i % a->rec_every == 0)
        sample(i);
      CfState d1, d2, d3, d4, t_;
      cf_rates(a->plant, s, tau, d1);
      if (a->stages == 1)
      { // semi-implicit Euler: eta first, then the configuration with the new eta's velocity
        t_ = s;
        t_.e0 = s.e0 + dt * d1.e0;
        t_.e1 = s.e1 + dt * d1.e1;
        const double c = std::cos(s.th), sn = std::sin(s.th);
        const double * k = a->plant;
        const double ux = k[0] * t_.e0 + k[2] * t_.e1, uy = k[1] * t_.e0 + k[3] * t_.e1;
        t_.x = s.x + dt * (c * ux - sn * uy);
        t_.y = s.y + dt * (sn * ux + c * uy);
        t_.th = s.th + dt * (k[4] * t_.e0 + k[5] * t_.e1);
        s = t_;
      }
      else
      {
        const double h2 = 0.5 * dt, sx = dt / 6.0;
        auto at = [&](const CfState & d, double h) {
          return CfState{s.x + h * d.x, s.y + h * d.y, s.th + h * d.th, s.e0 + h * d.e0, s.e1 + h * d.e1};
        };
        cf_rates(a->plant, at(d1, h2), tau, d2);
        cf_rates(a->plant, at(d2, h2), tau, d3);
        cf_rates(a->plant, at(d3, dt), tau, d4);
        s.x += sx * (((d1.x + 2.0 * d2.x) + 2.0 * d3.x) + d4.x);
        s.y += sx * (((d1.y + 2.0 * d2.y) + 2.0 * d3.y) + d4.y);
        s.th += sx * (((d1.th + 2.0 * d2.th) + 2.0 * d3.th) + d4.th);
        s.e0 += sx * (((d1.e0 + 2.0 * d2.e0) + 2.0 * d3.e0) + d4.e0);
        s.e1 += sx * (((d1.e1 + 2.0 * d2.e1) + 2.0 * d3.e1) + d4.e1);
      }
      if (!(std::fmax(std::fabs(s.e0), std::fabs(s.e1)) <= a->max_speed) || !std::isfinite(s.x) ||
          !std::isfinite(s.y) || !std::isfinite(s.th))
        return false;
    }
    if (n % a->every == 0)
      control(static_cast<double>(n) * dt);
    sample(n);
    // the moving window (mmpc.app.base_tune.candidate_metrics): samples with t < t_move, or all of them
    if (n_moving < 2)
    {
      n_moving = n_samples;
      t_last_moving = static_cast<double>(n) * dt;
    }
    for (int j = 0; j < 2; ++j)
    {
      double peak = 0.0;
      for (int64_t k = 0; k < n_moving; ++k)
        peak = std::fmax(peak, err[2 * k + j]);
      const double tol = a->relative ? a->band * peak : a->band;
      double ts = 0.0;
      if (tol > 0.0)
      {
        int64_t last = -1;
        for (int64_t k = n_moving - 1; k >= 0; --k)
          if (err[2 * k + j] > tol)
          {
            last = k;
            break;
          }
        if (last == n_moving - 1)
          ts = std::numeric_limits<double>::quiet_NaN();
        else if (last >= 0)
          ts = static_cast<double>(last + 1 < n_samples - 1 ? (last + 1) * a->rec_every : n) * dt;
      }
      a->settling[2 * b + j] = ts;
      a->final_error[2 * b + j] = err[2 * (n_moving - 1) + j];
      a->tau_max[2 * b + j] = tmax[j];
      a->tau_min[2 * b + j] = tmin[j];
    }
    a->window_end[b] = t_last_moving;
    a->sum_e2[b] = se2;
    a->sum_ed2[b] = sed2;
    return true;
  }

  inline void base_batch_run(const BaseBatchArgs * a)
  {
    const int64_t n_samples = (a->n_steps + a->rec_every - 1) / a->rec_every + 1;
    std::vector<double> err(static_cast<size_t>(2 * n_samples));
    for (int64_t b = 0; b < a->batch; ++b)
      a->diverged[b] = base_batch_one(a, b, err) ? 0 : 1;
  }
} // namespace mmpc

extern "C" {

void mmpc_base_batch_run(const mmpc::BaseBatchArgs * a)
{
  mmpc::base_batch_run(a);
}

} // extern "C"
