// fl-cmpc's QP stage in the kernel: mmpc.control.staged_qp.StagedSolve._solve_qp with DAQP's C API
// (daqp_route.hpp) on the rows cmpc_step wrote — the torque-only QP warm-started by the previous step's multipliers
// shifted one step (StagedSolve._warm_index), its solution's test on the state rows, the full QP with its cold
// retry, the fallback to the torque-only solution, the counters of the step. The same calls on the same
// workspaces as the Python staged solve makes through daqp's binding: the same solutions bit for bit
// (tests/test_cmpc_native.py). Included once, by kernel.cpp, after cmpc_step.hpp.

#pragma once

#include "cmpc_step.hpp"
#include "daqp_route.hpp"

namespace mmpc
{
  namespace cmpc
  {
    // The shifted multipliers of the previous solve (z of m rows): entry i of the torque rows takes warm_idx[i],
    // the other rows are kept.
    inline const double * shifted(CmpcStepArgs & a, const double * z, int m)
    {
      const int nz = a.n * a.nb;
      for (int i = 0; i < nz; ++i)
        a.z0[i] = z[a.warm_idx[i]];
      for (int i = nz; i < m; ++i)
        a.z0[i] = z[i];
      return a.z0;
    }

    // StagedSolve._solve_qp: writes x (the applied solution), the stage and the step's counters.
    inline void qp_stage(CmpcStepArgs & a)
    {
      DaqpQP & tau = *static_cast<DaqpQP *>(a.qp_tau);
      const int nz = a.n * a.nb, m = a.m;
      const bool warm = a.warm_start && a.has_prev;  // StagedSolve._warm: no warm start before a first plan
      a.iterations = 0, a.fallbacks = 0, a.cold_retries = 0;
      int it = 0;
      const double * z0 = warm && a.has_z_tau ? shifted(a, a.z_tau, nz) : nullptr;
      const int flag = tau.solve(a.g, a.C, a.lo, a.hi, z0, &it);
      for (int i = 0; i < nz; ++i)
        a.z_tau[i] = tau.lam[i], a.x[i] = tau.x[i];
      a.has_z_tau = 1;
      a.iterations += it;
      if (!daqp_ok(flag))  // not converged: the limits hold only through the safety clip; counted
        a.fallbacks += 1;
      a.stage = 1, a.applied = 1, a.qp_flag = flag, a.qp_iter = it;
      if (a.qp_full == nullptr || state_rows_ok(a))
        return;
      DaqpQP & full = *static_cast<DaqpQP *>(a.qp_full);
      a.stage = 2;
      z0 = warm && a.has_z_full ? shifted(a, a.z_full, m) : nullptr;
      int it_full = 0;
      int flag_full = full.solve(a.g, a.C, a.lo, a.hi, z0, &it_full);
      a.iterations += it_full;
      if (!daqp_ok(flag_full) && warm)  // a warm start can fail a feasible QP: one cold solve before the fallback
      {
        flag_full = full.solve(a.g, a.C, a.lo, a.hi, nullptr, &it_full);
        a.iterations += it_full;
        a.cold_retries += 1;
      }
      if (!daqp_ok(flag_full))
      {
        a.fallbacks += 1;  // the torque-only solution stays applied (a.x)
        return;
      }
      for (int i = 0; i < m; ++i)
        a.z_full[i] = full.lam[i];
      for (int i = 0; i < nz; ++i)
        a.x[i] = full.x[i];
      a.has_z_full = 1, a.applied = 2, a.qp_flag = flag_full, a.qp_iter = it_full;
    }
  } // namespace cmpc

  // The whole step: cmpc_step, and when a QP is needed and the stage is compiled (qp_tau set), the QP stage and
  // the torque. Returns cmpc_step's status (0 unconstrained, 1 a QP step).
  inline int cmpc_step_qp(CmpcStepArgs & a)
  {
    const int status = cmpc_step(a);
    a.stage = 0;
    if (status == 1 && a.qp_tau != nullptr)
    {
      cmpc::qp_stage(a);
      cmpc_torque(a);
    }
    return status;
  }
} // namespace mmpc
