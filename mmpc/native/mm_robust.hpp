// The robust mobile manipulator's laws in C++ (mmpc.control.mobile_manipulator_robust, base_track.hpp): the base's
// integral action with conditional integration (IntegralIOTracking.command), the arm's generalized-momentum
// observer (mmpc.control.observer.MomentumObserver: M by CRBA with its upper triangle mirrored, C(q, v)^T v - g by
// computeCoriolisMatrix and computeGeneralizedGravity), the compensation tau_arm = RNEA - r and the saturations
// (mmpc.control.laws.saturate: np.minimum(np.maximum(tau, -limit), limit)). Each operation is the Python one in its
// order; the products (`@`) go through numpy's own cblas_dgemv (the layouts numpy hands it), so the numbers are the
// Python loop's bit for bit (tests/test_native_mm_robust.py). The state lives in the Python objects' own arrays (z,
// r, the integral, beta, tau_prev: the kernel writes them in place); the two previous times are carried in the args.
// Included once, by base_track.hpp.

#pragma once

#include "robot.hpp"

#include <pinocchio/algorithm/rnea.hpp>

#include <cmath>
#include <cstdint>

namespace mmpc
{
  // cblas_dgemv with 64-bit integers (numpy's scipy_openblas64_: scipy_cblas_dgemv64_)
  using Gemv = void (*)(int, int, int64_t, int64_t, double, const double *, int64_t, const double *, int64_t, double,
    double *, int64_t);

  // The robust laws' terms and state (a part of BaseTrackArgs).
  struct RobustArgs
  {
    int32_t integral;    // 1: IntegralIOTracking: a_cmd += ki z
    int32_t banded;      // 1: z's step frozen per output while |e| > band
    const double * ki;   // 2 [1/s^3]
    const double * band; // 2 [m]
    double * z;          // in/out (2) [m s]: the base tracker's own array
    double z_t_prev;     // in/out: its _t_prev, NaN: None
    int32_t n_obs;       // the observer's joints (the arm's), 0: no observer
    int32_t pad;
    void * obs;          // the observer's copy of the arm model (its own data)
    const double * gain; // n_obs [1/s]
    double * r;          // in/out: the observer's arrays (r, _integral, _beta, _tau_prev)
    double * integ;
    double * beta;
    double * tau_prev;
    double t_prev;            // in/out: the observer's _t_prev, NaN: None
    const double * tau_limit; // the controller's limit (one per actuator), null: none
    const double * sim_limit; // the simulator's (sim.tau_limit), null: none
  };

  // np.maximum / np.minimum of two floats (NaN propagates from either)
  inline double np_max(double x, double y)
  {
    return (x >= y || std::isnan(x)) ? x : y;
  }

  inline double np_min(double x, double y)
  {
    return (x <= y || std::isnan(x)) ? x : y;
  }

  // saturate(tau, limit) = np.minimum(np.maximum(tau, -limit), limit), in place (n entries)
  inline void saturate(double * tau, const double * limit, int n)
  {
    for (int j = 0; j < n; ++j)
      tau[j] = np_min(np_max(tau[j], -limit[j]), limit[j]);
  }

  // IntegralIOTracking.command after the PD law (a_cmd, y, y_ref = the reference's position): z advanced, a_cmd += ki z.
  inline void integral_step(RobustArgs & s, double t, const double * y, const double * y_ref, double * a_cmd)
  {
    if (!s.integral)
      return;
    if (!std::isnan(s.z_t_prev) && std::isfinite(t) && t > s.z_t_prev)
    {
      const double h = t - s.z_t_prev;
      for (int j = 0; j < 2; ++j)
      {
        const double e = y_ref[j] - y[j];
        const double step = h * e;
        s.z[j] += (!s.banded || std::abs(e) <= s.band[j]) ? step : 0.0;
      }
    }
    if (std::isfinite(t))
      s.z_t_prev = t;
    for (int j = 0; j < 2; ++j)
      a_cmd[j] += s.ki[j] * s.z[j];
  }

  // MomentumObserver.momentum: p = where(upper, M, M.T) @ v (a C-ordered matrix: numpy's gemv, row-major, no trans)
  inline void obs_momentum(Robot & A, Gemv gemv, const VectorXd & q, const double * v, double * p)
  {
    const int n = A.model.nv;
    const Eigen::MatrixXd & M = crba(A, q); // symmetric: its column-major buffer is the row-major one
    gemv(101, 111, n, n, 1.0, M.data(), n, v, 1, 0.0, p, 1);
  }

  // MomentumObserver._beta_of into s.beta: c.T @ v - g (pin's c is C-ordered, so c.T is Fortran-ordered: numpy's gemv
  // row-major and transposed on c's row-major buffer)
  inline void obs_beta(RobustArgs & s, Robot & A, Gemv gemv, const VectorXd & q, const double * v)
  {
    const int n = A.model.nv;
    const CRef qr(q), vr(CMap(v, n));
    const Eigen::MatrixXd & C =
      pinocchio::computeCoriolisMatrix<double, 0, pinocchio::JointCollectionDefaultTpl, CRef, CRef>(
        A.model, A.data, qr, vr);
    const Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor> c = C;
    VectorXd ctv(n);
    gemv(101, 112, n, n, 1.0, c.data(), n, v, 1, 0.0, ctv.data(), 1);
    const VectorXd & g =
      pinocchio::computeGeneralizedGravity<double, 0, pinocchio::JointCollectionDefaultTpl, CRef>(A.model, A.data, qr);
    for (int j = 0; j < n; ++j)
      s.beta[j] = ctv[j] - g[j];
  }

  // MomentumObserver.update(t, q, v) (reset when it has no previous time): r in s.r
  inline void obs_update(RobustArgs & s, Gemv gemv, double t, const VectorXd & q, const double * v)
  {
    Robot & A = *static_cast<Robot *>(s.obs);
    const int n = s.n_obs;
    VectorXd p(n);
    if (std::isnan(s.t_prev))
    {
      obs_momentum(A, gemv, q, v, p.data());
      for (int j = 0; j < n; ++j)
      {
        s.r[j] = 0.0;
        s.integ[j] = p[j];
        s.tau_prev[j] = 0.0;
      }
      obs_beta(s, A, gemv, q, v);
      s.t_prev = t;
      return;
    }
    const double h = t - s.t_prev;
    if (h > 0.0 && std::isfinite(h))
    {
      for (int j = 0; j < n; ++j)
        s.integ[j] += h * ((s.tau_prev[j] + s.beta[j]) + s.r[j]);
      obs_momentum(A, gemv, q, v, p.data());
      for (int j = 0; j < n; ++j)
        s.r[j] = s.gain[j] * (p[j] - s.integ[j]);
      s.t_prev = t;
    }
    obs_beta(s, A, gemv, q, v);
  }

  // RobustMobileManipulatorController.__call__ after the base-then-arm torques (tau: m entries, the arm's from
  // tau + 2): tau_arm -= r, the controller's saturation, the observer told the saturated arm torques.
  inline void robust_finish(RobustArgs & s, double * tau, int m)
  {
    const int n = s.n_obs;
    for (int j = 0; j < n; ++j)
      tau[2 + j] -= s.r[j];
    if (s.tau_limit)
      saturate(tau, s.tau_limit, m);
    for (int j = 0; j < n; ++j)
      s.tau_prev[j] = tau[2 + j];
  }
} // namespace mmpc
