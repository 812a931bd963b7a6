// mmpc native kernel: the fused computed-torque closed loop of mmpc.sim.closed_loop in C++ (this file), and the
// reduced dynamics and integration step of a differential-drive base (base_step.hpp), the batched loop's common
// case (batch.hpp), the general loop's step (plant_step.hpp), the base's tracking loop (base_track.hpp) and a batch
// of base runs on the closed-form dynamics (base_batch.hpp). One translation unit:
// robot.hpp (the copied robot and the calls into the library), shared_pass.hpp (RNEA and ABA in one sweep).
//
// The dynamics are Pinocchio's own: this file links libpinocchio_default (the library behind the `pin`
// wheel's Python bindings) and calls its compiled instantiations of rnea, aba and crba. The loop's ABA, and its
// RNEA when the controller's model is the plant's, run as shared_pass.hpp regroups Pinocchio's steps (one
// forward sweep for both, no unused outputs): the same numbers bit for bit, 13-15 % less work per step.
//
// The model is rebuilt here from plain arrays (mmpc/native/__init__.py reads them off a pin.Model): one
// joint per body, revolute (also continuous, nq = 2) or prismatic about a fixed axis, with the joint placement, the
// body inertia at the joint frame, the armature and the gravity. Python checks the copy against pin.rnea /
// pin.aba before using it.
//
// A C ABI (ctypes), no Python headers: built by the package's build backend (CMakeLists.txt: `pip install .`),
// or at run time by `python -m mmpc.native.build`. mmpc_layout reports what the loader checks before using it.

#include "base_step.hpp"
#include "base_track.hpp"
#include "base_batch.hpp"
#include "batch.hpp"
#include "cmpc_qp.hpp"
#include "cmpc_step.hpp"
#include "daqp_route.hpp"
#include "plant_step.hpp"
#include "robot.hpp"

#include <cmath>
#include <cstdint>
#include <new>

namespace
{
  using namespace mmpc;

  pinocchio::JointModel joint_of(int kind, const double * axis)
  {
    const Eigen::Vector3d u(axis[0], axis[1], axis[2]);
    switch (kind)
    {
    case 0:
      return pinocchio::JointModelRX();
    case 1:
      return pinocchio::JointModelRY();
    case 2:
      return pinocchio::JointModelRZ();
    case 3:
      return pinocchio::JointModelRevoluteUnaligned(u);
    case 4:
      return pinocchio::JointModelPX();
    case 5:
      return pinocchio::JointModelPY();
    case 6:
      return pinocchio::JointModelPZ();
    case 7:
      return pinocchio::JointModelPrismaticUnaligned(u);
    case 8:
      return pinocchio::JointModelRUBX();
    case 9:
      return pinocchio::JointModelRUBY();
    default:
      return pinocchio::JointModelRUBZ();
    }
  }
} // namespace

extern "C" {

// Bumped whenever a signature or the FusedArgs layout changes (checked by the Python loader).
int mmpc_abi_version()
{
  return 16;
}

// njoints bodies after the universe; per joint: parent index, kind (0-2 RX RY RZ, 3 revolute about axis,
// 4-6 PX PY PZ, 7 prismatic along axis, 8-10 continuous (unbounded, nq = 2) about X Y Z), axis (3), placement (12: rotation row-major, translation),
// inertia (10: mass, lever (3), rotational inertia about the centre of mass xx xy yy xz yz zz).
// armature: nv values; gravity: 3 values [m/s^2]. Returns NULL on failure.
void * mmpc_robot_new(
  int njoints,
  const int * parents,
  const int * kinds,
  const double * axes,
  const double * placements,
  const double * inertias,
  const double * armature,
  const double * gravity)
{
  try
  {
    Model m;
    for (int j = 0; j < njoints; ++j)
    {
      const double * P = placements + 12 * j;
      Eigen::Matrix3d R;
      R << P[0], P[1], P[2], P[3], P[4], P[5], P[6], P[7], P[8];
      const pinocchio::SE3 placement(R, Eigen::Vector3d(P[9], P[10], P[11]));
      const double * I = inertias + 10 * j;
      const pinocchio::Symmetric3 inertia(I[4], I[5], I[6], I[7], I[8], I[9]);
      const pinocchio::Inertia body(I[0], Eigen::Vector3d(I[1], I[2], I[3]), inertia);
      const auto id = m.addJoint(
        static_cast<pinocchio::JointIndex>(parents[j]), joint_of(kinds[j], axes + 3 * j), placement,
        "j" + std::to_string(j + 1));
      m.inertias[id] = body; // as stored, not appended (appending to the zero inertia rounds)
    }
    m.armature = CMap(armature, m.nv);
    m.gravity.linear(Eigen::Vector3d(gravity[0], gravity[1], gravity[2]));
    return new Robot(m, std::vector<int>(kinds, kinds + njoints));
  }
  catch (...)
  {
    return nullptr;
  }
}

// An independent copy of a copy (its own data): what NativeRobot.create hands out from its checked templates.
void * mmpc_robot_clone(void * robot)
{
  try
  {
    const Robot & r = *static_cast<Robot *>(robot);
    return new Robot(r.model, r.pass.kinds);
  }
  catch (...)
  {
    return nullptr;
  }
}

void mmpc_robot_free(void * robot)
{
  delete static_cast<Robot *>(robot);
}

int mmpc_robot_nv(void * robot)
{
  return static_cast<Robot *>(robot)->model.nv;
}

int mmpc_robot_nq(void * robot)
{
  return static_cast<Robot *>(robot)->model.nq;
}

void mmpc_rnea(void * robot, const double * q, const double * v, const double * a, double * tau)
{
  Robot & r = *static_cast<Robot *>(robot);
  const int n = r.model.nv;
  Map(tau, n) = rnea(r, CMap(q, r.model.nq), CMap(v, n), CMap(a, n));
}

void mmpc_aba(void * robot, const double * q, const double * v, const double * tau, double * a)
{
  Robot & r = *static_cast<Robot *>(robot);
  const int n = r.model.nv;
  Map(a, n) = aba(r, CMap(q, r.model.nq), CMap(v, n), CMap(tau, n));
}

// ABA through shared_pass.hpp (what the loop runs): equal to mmpc_aba bit for bit.
void mmpc_aba_lean(void * robot, const double * q, const double * v, const double * tau, double * a)
{
  Robot & r = *static_cast<Robot *>(robot);
  const int n = r.model.nv;
  Map(a, n) = aba_lean(r, CMap(q, r.model.nq), CMap(v, n), CMap(tau, n));
}

// One shared sweep: tau = RNEA(q, v, a_cmd), then ddq = ABA(q, v, tau) on the same model; equal to mmpc_rnea
// followed by mmpc_aba bit for bit.
void mmpc_rnea_aba(void * robot, const double * q, const double * v, const double * a_cmd, double * tau, double * a)
{
  Robot & r = *static_cast<Robot *>(robot);
  const int n = r.model.nv;
  const CMap ac(a_cmd, n);
  r.pass.forward(r.model, r.data, CMap(q, r.model.nq), CMap(v, n), &ac);
  Map(tau, n) = r.pass.rnea_backward(r.model, r.data, ac);
  Map(a, n) = r.pass.aba_rest(r.model, r.data, CMap(tau, n));
}

// M(q) (both triangles) and tau = RNEA(q, v, a) in one sweep (shared_pass.hpp crba_rnea, what a base's step
// runs): equal to mmpc_crba and mmpc_rnea bit for bit.
void mmpc_crba_rnea(void * robot, const double * q, const double * v, const double * a, double * M, double * tau)
{
  Robot & r = *static_cast<Robot *>(robot);
  const int n = r.model.nv;
  const CMap ac(a, n);
  r.pass.crba_rnea(r.model, r.data, CMap(q, r.model.nq), CMap(v, n), ac);
  r.data.M.triangularView<Eigen::StrictlyLower>() = r.data.M.transpose().triangularView<Eigen::StrictlyLower>();
  Eigen::Map<Eigen::MatrixXd>(M, n, n) = r.data.M;
  Map(tau, n) = r.data.tau;
}

// The joint-space inertia M(q) (nv x nv, row-major = column-major: symmetric), both triangles filled.
void mmpc_crba(void * robot, const double * q, double * M)
{
  Robot & r = *static_cast<Robot *>(robot);
  const int n = r.model.nv;
  Eigen::Map<Eigen::MatrixXd>(M, n, n) = crba(r, CMap(q, r.model.nq));
}


// One call of the fused loop: see mmpc/native/__init__.py (FusedArgs) for the meaning of every field.
struct FusedArgs
{
  void * ctrl;
  void * plant;
  int64_t i0;      // global index of the first step
  int64_t n_steps; // steps in this call
  int64_t k;       // in/out: next recording row
  int64_t bad;     // out: global index of the step whose next state diverged, or -1
  int32_t stages;  // 1: semi-implicit Euler, 4: RK4
  int32_t every;   // control every `every` steps (global index multiple of it)
  int32_t rec_every;
  int32_t pad;
  double dt;
  double max_speed;
  const double * kp;
  const double * kd;
  const double * q_goal;
  const double * lim; // NULL: no saturation
  double * q;         // in/out: state at step i0 (out: after the last step, or the divergent next state)
  double * v;
  double * tau;   // in/out: held torque
  double * a_cmd; // in/out: the controller's last a_cmd
  double * y;     // in/out: the state the controller last measured
  double * rec_t; // recording rows (row-major, nv columns), written from row k on
  double * rec_q;
  double * rec_w;
  double * rec_a;
  double * rec_tau;
  double * rec_y;
  double * rec_a_cmd;
  // encoder noise and actuation delay (mmpc.sim.closed_loop's `measure` and `command`), by control index
  // c = i / every: the controller sees q + noise[c] (NULL: no noise); with delay > 0 the command of instant
  // c is stored in cmds[c] and the torque applied is cmds[c - delay] (zero before the first delay instants).
  const double * noise;
  double * cmds;
  int32_t delay;
  int32_t pad2;
};

// The thesis's computed torque (eq. 2.28-2.29) with the PD law a_cmd = kp (q_goal - q_m) - kd v on the
// controller's model at the measured q_m, held over `every` steps, saturated, delayed, on the plant's forward
// dynamics (eq. 2.12);
// the arithmetic of mmpc.sim.integrators in the same order. Returns the number of steps taken.
int64_t mmpc_fused_run(FusedArgs * a)
{
  Robot & C = *static_cast<Robot *>(a->ctrl);
  Robot & P = *static_cast<Robot *>(a->plant);
  const int n = P.model.nv;
  const double dt = a->dt, h = 0.5 * dt, s = dt / 6.0, max_speed = a->max_speed;
  const CMap kp(a->kp, n), kd(a->kd, n), goal(a->q_goal, n);
  Map q(a->q, n), v(a->v, n), tau(a->tau, n), a_cmd(a->a_cmd, n), y(a->y, n);
  VectorXd a1(n), a2(n), a3(n), a4(n), qs(n), vs(n), v2(n), v3(n), qn(n), vn(n), qm(n), cmd(n);
  const bool shared = &C == &P && !a->noise;
  a->bad = -1;
  int64_t k = a->k;
  int64_t done = 0;
  for (int64_t i = a->i0; i < a->i0 + a->n_steps; ++i)
  {
    if (i % a->every == 0)
    {
      const int64_t c = i / a->every;
      if (a->noise)
        qm = q + CMap(a->noise + c * n, n);
      else
        qm = q;
      a_cmd = kp.cwiseProduct(goal - qm) + kd.cwiseProduct(-v);
      y = qm;
      if (shared)
      { // the controller's model is the plant's, at the plant's state: one sweep for RNEA and ABA
        P.pass.forward(P.model, P.data, q, v, &a_cmd);
        cmd = P.pass.rnea_backward(P.model, P.data, a_cmd);
      }
      else
        cmd = rnea(C, qm, v, a_cmd);
      if (a->lim)
      {
        const CMap lim(a->lim, n);
        cmd = cmd.cwiseMax(-lim).cwiseMin(lim);
      }
      if (a->delay > 0)
      {
        Map(a->cmds + c * n, n) = cmd;
        if (c >= a->delay)
          tau = CMap(a->cmds + (c - a->delay) * n, n);
        else
          tau.setZero();
      }
      else
        tau = cmd;
      if (shared)
        a1 = P.pass.aba_rest(P.model, P.data, tau);
    }
    if (!shared || i % a->every != 0)
      a1 = aba_lean(P, q, v, tau);
    if (a->stages == 1)
    { // semi_implicit_euler_step_rate: v+ = v + dt a, q+ = q + dt v+
      vn = v + dt * a1;
      qn = q + dt * vn;
    }
    else
    { // rk4_step_rate with dq = v
      qs = q + h * v;
      vs = v + h * a1;
      a2 = aba_lean(P, qs, vs, tau);
      v2 = vs;
      qs = q + h * v2;
      vs = v + h * a2;
      a3 = aba_lean(P, qs, vs, tau);
      v3 = vs;
      qs = q + dt * v3;
      vs = v + dt * a3;
      a4 = aba_lean(P, qs, vs, tau);
      qn = q + s * (((v + 2.0 * v2) + 2.0 * v3) + vs);
      vn = v + s * (((a1 + 2.0 * a2) + 2.0 * a3) + a4);
    }
    if (i % a->rec_every == 0)
    {
      a->rec_t[k] = static_cast<double>(i) * dt;
      Map(a->rec_q + k * n, n) = q;
      Map(a->rec_w + k * n, n) = v;
      Map(a->rec_a + k * n, n) = a1;
      Map(a->rec_tau + k * n, n) = tau;
      Map(a->rec_y + k * n, n) = y;
      Map(a->rec_a_cmd + k * n, n) = a_cmd;
      ++k;
    }
    q = qn;
    v = vn;
    ++done;
    if (!(v.cwiseAbs().maxCoeff<Eigen::PropagateNaN>() <= max_speed) || !q.allFinite())
    {
      a->bad = i;
      break;
    }
  }
  a->k = k;
  return done;
}

// The floor of bench/closed_loop.py in C++: at each given state, rnea then `stages` aba, nothing else.
void mmpc_floor(
  void * ctrl,
  void * plant,
  int64_t n_steps,
  int32_t stages,
  const double * qs,
  const double * vs,
  const double * a_cmds,
  double * out)
{
  Robot & C = *static_cast<Robot *>(ctrl);
  Robot & P = *static_cast<Robot *>(plant);
  const int n = P.model.nv;
  for (int64_t i = 0; i < n_steps; ++i)
  {
    const CMap q(qs + i * n, n), v(vs + i * n, n);
    const VectorXd & tau = rnea(C, q, v, CMap(a_cmds + i * n, n));
    for (int32_t j = 0; j < stages; ++j)
      Map(out + i * n, n) = aba(P, q, v, tau);
  }
}

// The same work as mmpc_floor through shared_pass.hpp (one model): one sweep for RNEA and the first ABA.
void mmpc_floor_shared(
  void * robot, int64_t n_steps, int32_t stages, const double * qs, const double * vs, const double * a_cmds,
  double * out)
{
  Robot & P = *static_cast<Robot *>(robot);
  const int n = P.model.nv;
  for (int64_t i = 0; i < n_steps; ++i)
  {
    const CMap q(qs + i * n, n), v(vs + i * n, n), ac(a_cmds + i * n, n);
    P.pass.forward(P.model, P.data, q, v, &ac);
    const VectorXd & tau = P.pass.rnea_backward(P.model, P.data, ac);
    Map(out + i * n, n) = P.pass.aba_rest(P.model, P.data, tau);
    for (int32_t j = 1; j < stages; ++j)
      Map(out + i * n, n) = aba_lean(P, q, v, tau);
  }
}

namespace
{
  // The floor of a base's step (bench/mobile.py): at each given state, `reps` times crba + rnea on the whole model
  // (the reduced dynamics' Pinocchio calls: RK4 evaluates them 4 times a step), nothing else; `shared`: the same
  // work as the step runs it (shared_pass.hpp crba_rnea: one sweep for both, M's upper triangle only).
  void floor_crba_rnea(
    Robot & P, bool shared, int64_t n_steps, int32_t reps, const double * qs, const double * vs, const double * as,
    double * out)
  {
    const int nq = P.model.nq, n = P.model.nv;
    for (int64_t i = 0; i < n_steps; ++i)
    {
      const CMap q(qs + i * nq, nq), v(vs + i * n, n), a(as + i * n, n);
      for (int32_t j = 0; j < reps; ++j)
      {
        out[i] = (shared ? P.pass.crba_rnea(P.model, P.data, q, v, a) : crba(P, q))(0, 0);
        Map(out + n_steps, n) = shared ? P.data.tau : rnea(P, q, v, a);
      }
    }
  }
} // namespace

void mmpc_floor_crba_rnea(
  void * robot, int64_t n_steps, int32_t reps, const double * qs, const double * vs, const double * as, double * out)
{
  floor_crba_rnea(*static_cast<Robot *>(robot), false, n_steps, reps, qs, vs, as, out);
}

void mmpc_floor_crba_rnea_shared(
  void * robot, int64_t n_steps, int32_t reps, const double * qs, const double * vs, const double * as, double * out)
{
  floor_crba_rnea(*static_cast<Robot *>(robot), true, n_steps, reps, qs, vs, as, out);
}

// What mmpc/native/__init__.py checks before it uses this library (a mismatch: the library is not used): the ABI
// version, the sizes of the argument structs it mirrors in ctypes, and the Pinocchio the library was compiled
// against (the headers it inlined must be those of the libpinocchio_default it links at run time).
// Writes min(n, 10) values; returns how many it has.
int mmpc_layout(int64_t * out, int n)
{
  const int64_t values[] = {
    mmpc_abi_version(),
    static_cast<int64_t>(sizeof(FusedArgs)),
    static_cast<int64_t>(sizeof(mmpc::BatchArgs)),
    static_cast<int64_t>(sizeof(mmpc::BaseStepArgs)),
    static_cast<int64_t>(sizeof(mmpc::PlantStepArgs)),
    static_cast<int64_t>(sizeof(mmpc::BaseTrackArgs)),
    static_cast<int64_t>(sizeof(mmpc::BaseBatchArgs)),
    PINOCCHIO_MAJOR_VERSION,
    PINOCCHIO_MINOR_VERSION,
    PINOCCHIO_PATCH_VERSION,
  };
  const int total = static_cast<int>(sizeof(values) / sizeof(values[0]));
  for (int i = 0; i < n && i < total; ++i)
    out[i] = values[i];
  return total;
}

#ifndef MMPC_SOURCE_HASH
#define MMPC_SOURCE_HASH "" // the run-time build (build.py) names its file by a key of the sources instead
#endif

// The hash of the sources this library was built from (CMakeLists.txt), "" for the run-time build.
const char * mmpc_source_hash()
{
  return MMPC_SOURCE_HASH;
}

// fl-cmpc's step around its QP (cmpc_step.hpp): 0 when the unconstrained minimiser met every row (the torque
// written), 1 when the caller solves a QP and then calls mmpc_cmpc_torque.
// With qp_tau set the QP stage runs here too (cmpc_qp.hpp) and the torque is written on every step.
int mmpc_cmpc_step(mmpc::CmpcStepArgs * a)
{
  return mmpc::cmpc_step_qp(*a);
}

// A DAQP workspace on DAQP's C API (daqp_route.hpp): H (n, n) fixed, m rows; null when allocation fails, *flag
// setup's exit flag (< 0: failed, the workspace freed).
void * mmpc_daqp_new(const mmpc::DaqpApi * api, int n, int m, const double * H, double primal_tol, int iter_limit,
                     int * flag)
{
  auto * qp = new (std::nothrow) mmpc::DaqpQP();
  if (qp == nullptr)
    return nullptr;
  *flag = qp->setup(*api, n, m, H, primal_tol, iter_limit);
  if (*flag < 0)
  {
    delete qp;
    return nullptr;
  }
  return qp;
}

void mmpc_daqp_free(void * qp)
{
  delete static_cast<mmpc::DaqpQP *>(qp);
}

// One solve (Daqp._backend): z0 null for a cold start; x (n,), lam (m,) out; returns DAQP's exit flag.
int mmpc_daqp_solve(void * handle, const double * g, const double * C, const double * lo, const double * hi,
                    const double * z0, double * x, double * lam, int * iterations)
{
  auto & qp = *static_cast<mmpc::DaqpQP *>(handle);
  const int flag = qp.solve(g, C, lo, hi, z0, iterations);
  for (int i = 0; i < qp.n; ++i)
    x[i] = qp.x[i];
  for (int i = 0; i < qp.m; ++i)
    lam[i] = qp.lam[i];
  return flag;
}

// The settings DAQP allocates for a workspace (its defaults), read through the workspace's settings pointer: the
// loader compares them with daqp_default_settings' to check the workspace layout (mmpc/native/daqp.py).
int mmpc_daqp_settings(const mmpc::DaqpApi * api, void * out, int size)
{
  if (size != static_cast<int>(sizeof(mmpc::daqp::Settings)))
    return -1;
  void * work = std::calloc(1, mmpc::daqp::WORKSPACE_BYTES);
  if (work == nullptr)
    return -1;
  api->allocate_settings(work);
  mmpc::daqp::Settings * s;
  std::memcpy(&s, static_cast<char *>(work) + mmpc::daqp::SETTINGS_OFFSET, sizeof(s));
  if (s == nullptr)
  {
    std::free(work);
    return -1;
  }
  std::memcpy(out, s, sizeof(*s));
  std::free(s);
  std::free(work);
  return 0;
}

int mmpc_cmpc_state_rows_ok(const mmpc::CmpcStepArgs * a)
{
  return mmpc::cmpc_state_rows_ok(*a);
}

void mmpc_cmpc_torque(mmpc::CmpcStepArgs * a)
{
  mmpc::cmpc_torque(*a);
}

int64_t mmpc_cmpc_args_size()
{
  return static_cast<int64_t>(sizeof(mmpc::CmpcStepArgs));
}

} // extern "C"
