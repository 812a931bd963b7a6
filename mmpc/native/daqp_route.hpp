// DAQP's C API, called through the function pointers Python resolves in the installed `daqp` extension
// (mmpc/native/daqp.py: the extension exports DAQP's C symbols; the kernel links nothing of DAQP). One workspace
// per QP, set up and updated exactly as mmpc.control.qp.Daqp does through daqp's Python binding (daqp.Model:
// setup with a dummy C, then per solve `update(f, A, bupper, blower, sense)` and `solve()`), so a solve here is
// the binding's solve bit for bit. The structs are DAQP 0.11's (read off the extension's debug information;
// pyproject.toml pins daqp to 0.11.x): only the fields used are named, the workspace is opaque but for its
// `settings` pointer. Python checks the whole route against the binding at first use and declines it on any
// difference (mmpc/native/daqp.py). Included once, by kernel.cpp.

#pragma once

#include <cstdint>
#include <cstdlib>
#include <cstring>
#include <new>
#include <vector>

namespace mmpc
{
  namespace daqp
  {
    // include/types.h of DAQP 0.11 (c_float = double)
    struct Problem
    {
      int n, m, ms;
      double * H;
      double * f;
      double * A;
      double * bupper;
      double * blower;
      int * sense;
      int * break_points;
      int nh;
      int problem_type;
    };
    struct Settings
    {
      double primal_tol, dual_tol, zero_tol, pivot_tol, progress_tol;
      int cycle_tol, iter_limit;
      double fval_bound, eps_prox, eta_prox, rho_soft, rel_subopt, abs_subopt, sing_tol, refactor_tol, time_limit,
        w_soft;
      int eq_reduction, presolve;
    };
    struct Result
    {
      double * x;
      double * lam;
      double fval, soft_slack;
      int exitflag, iter, nodes;
      double solve_time, setup_time;
    };
    static_assert(sizeof(Problem) == 80 && sizeof(Settings) == 136 && sizeof(Result) == 64, "DAQP 0.11 layouts");
    constexpr std::size_t WORKSPACE_BYTES = 328;   // sizeof(DAQPWorkspace)
    constexpr std::size_t SETTINGS_OFFSET = 224;   // offsetof(DAQPWorkspace, settings)
    constexpr int UPDATE_MASK = 2 | 4 | 8 | 16;    // DAQP_UPDATE_M | _v | _d | _sense: what Model.update sets
    constexpr double INF = 1.0e20;                 // mmpc.control.qp._INF: what the backends read as no bound
  } // namespace daqp

  // The functions of the extension (their addresses, from Python).
  struct DaqpApi
  {
    void (*allocate_settings)(void * work);
    int (*setup_main)(daqp::Problem * qp, void * work, double * setup_time, int init_mask);
    int (*update_ldp)(int mask, void * work, daqp::Problem * qp);
    void (*solve)(daqp::Result * res, void * work);
    void (*free_workspace)(void * work);
    void (*free_ldp)(void * work);
  };

  // One QP of n variables and m rows l <= C x <= u with a fixed H: mmpc.control.qp.Daqp in C.
  struct DaqpQP
  {
    DaqpApi api;
    void * work = nullptr;
    int n = 0, m = 0;
    daqp::Problem qp{};
    std::vector<double> H, f0, C0, lo, hi, x, lam;
    std::vector<int> sense;

    daqp::Settings * settings() const
    {
      daqp::Settings * s;
      std::memcpy(&s, static_cast<char *>(work) + daqp::SETTINGS_OFFSET, sizeof(s));
      return s;
    }

    // Daqp.__init__: the settings, then setup on H with a dummy C (C0[i, i % n] = 1, -1 <= C0 x <= 1), as
    // daqp.Model.setup does it (the settings saved before and restored after). Returns setup's flag (< 0: failed).
    int setup(const DaqpApi & functions, int n_, int m_, const double * H_, double primal_tol, int iter_limit)
    {
      api = functions, n = n_, m = m_;
      work = std::calloc(1, daqp::WORKSPACE_BYTES);
      if (work == nullptr)
        return -100;
      api.allocate_settings(work);
      daqp::Settings * s = settings();
      s->primal_tol = primal_tol, s->iter_limit = iter_limit;
      const daqp::Settings saved = *s;
      H.assign(H_, H_ + static_cast<std::size_t>(n) * n);
      f0.assign(n, 0.0), C0.assign(static_cast<std::size_t>(m) * n, 0.0);
      for (int i = 0; i < m; ++i)
        C0[static_cast<std::size_t>(i) * n + i % n] = 1.0;
      lo.assign(m, -1.0), hi.assign(m, 1.0), sense.assign(m, 0), x.assign(n, 0.0), lam.assign(m, 0.0);
      qp = daqp::Problem{n, m, 0, H.data(), f0.data(), C0.data(), hi.data(), lo.data(), sense.data(), nullptr, 0, 0};
      double t = 0.0;
      const int flag = api.setup_main(&qp, work, &t, 0);
      if (flag < 0)  // setup freed its workspace and let go of the settings it did not allocate (ours): free both
      {
        std::free(s);
        std::free(work);
        work = nullptr;
        return flag;
      }
      *settings() = saved;
      return flag;
    }

    ~DaqpQP()
    {
      if (work != nullptr)
      {
        api.free_workspace(work);
        api.free_ldp(work);
        std::free(work);
      }
    }

    // Daqp._backend after _Base.solve's clip of the bounds to ±1e20: the warm start is the active set of z0
    // (1 where z0 > 0, 3 where z0 < 0), none when z0 is null. x, lam: the solution; returns DAQP's exit flag.
    int solve(const double * g, const double * C, const double * lower, const double * upper, const double * z0,
              int * iterations)
    {
      for (int i = 0; i < m; ++i)
      {
        lo[i] = lower[i] < -daqp::INF ? -daqp::INF : lower[i];  // np.maximum: NaN stays NaN
        hi[i] = upper[i] > daqp::INF ? daqp::INF : upper[i];
        sense[i] = z0 == nullptr ? 0 : (z0[i] < 0.0 ? 3 : (z0[i] != 0.0 ? 1 : 0));
      }
      qp.f = const_cast<double *>(g), qp.A = const_cast<double *>(C);
      qp.bupper = hi.data(), qp.blower = lo.data(), qp.sense = sense.data();
      api.update_ldp(daqp::UPDATE_MASK, work, &qp);
      daqp::Result res{x.data(), lam.data(), 0.0, 0.0, 0, 0, 0, 0.0, 0.0};
      api.solve(&res, work);
      *iterations = res.iter;
      return res.exitflag;
    }
  };

  // DAQP's exit flags that mean solved (1 optimal, 2 optimal with soft slack): QPSolution.ok
  inline bool daqp_ok(int flag)
  {
    return flag == 1 || flag == 2;
  }
} // namespace mmpc
