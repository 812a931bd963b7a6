// RNEA and ABA sharing their first pass: the step of the computed-torque loop with one kinematic sweep.
//
// A step of the loop evaluates tau = RNEA(q, v, a_cmd) on the controller's model and then ddq = ABA(q, v, tau)
// on the plant's. When the two are the same model at the same state (no mismatch, no encoder noise), both
// algorithms open with the same forward sweep: the joint transforms liMi(q), the body velocities v_i, the
// bias accelerations c_i = c_J + v_i x v_J, the momenta h_i = I_i v_i and the bias forces v_i x* h_i
// (Featherstone 2008, tables 5.1 and 7.1). Pinocchio's API runs that sweep twice, and its LOCAL-convention
// ABA then also computes the body accelerations and forces (data.a, data.f) that a simulation never reads.
//
// The functions below are Pinocchio's own steps (src/algorithm/rnea.hxx, aba.hxx of pin 4.1: RneaForwardStep,
// RneaBackwardStep, AbaLocalConventionForwardStep1/BackwardStep/ForwardStep2), statement for statement and on
// Pinocchio's joint models and spatial types, regrouped so that the sweep runs once and nothing unused is
// computed. Every floating-point operation that reaches tau or ddq is the one Pinocchio performs, in the same
// order: the results equal pin.rnea and pin.aba bit for bit (tests/test_native.py checks it for every joint
// kind and for the robots mmpc ships).

#pragma once

#include <pinocchio/multibody.hpp>
#include <pinocchio/algorithm/aba.hpp>
#include <pinocchio/algorithm/crba.hpp>

#include <vector>

namespace mmpc
{
  using Model = pinocchio::Model;
  using Data = pinocchio::Data;

  // The joint kinds kernel.cpp copies (see joint_of there), dispatched without Pinocchio's 25-type visitor:
  // only these eleven instantiations are compiled.
  // Pinocchio's steps read a joint's data through JointDataBase (M(), v(), c(), S(), Dinv(), UDinv()).
  template<typename JD>
  inline pinocchio::JointDataBase<JD> & base(JD & d)
  {
    return d;
  }

  template<typename Fn>
  inline void with_joint(int kind, const Model::JointModel & jm, Data::JointData & jd, Fn && fn)
  {
    using namespace pinocchio;
    const auto & m = jm.toVariant();
    auto & d = jd.toVariant();
    switch (kind)
    {
    case 0:
      return fn(boost::get<JointModelRX>(m), base(boost::get<JointDataRX>(d)));
    case 1:
      return fn(boost::get<JointModelRY>(m), base(boost::get<JointDataRY>(d)));
    case 2:
      return fn(boost::get<JointModelRZ>(m), base(boost::get<JointDataRZ>(d)));
    case 3:
      return fn(boost::get<JointModelRevoluteUnaligned>(m), base(boost::get<JointDataRevoluteUnaligned>(d)));
    case 4:
      return fn(boost::get<JointModelPX>(m), base(boost::get<JointDataPX>(d)));
    case 5:
      return fn(boost::get<JointModelPY>(m), base(boost::get<JointDataPY>(d)));
    case 6:
      return fn(boost::get<JointModelPZ>(m), base(boost::get<JointDataPZ>(d)));
    case 7:
      return fn(boost::get<JointModelPrismaticUnaligned>(m), base(boost::get<JointDataPrismaticUnaligned>(d)));
    case 8:
      return fn(boost::get<JointModelRUBX>(m), base(boost::get<JointDataRUBX>(d)));
    case 9:
      return fn(boost::get<JointModelRUBY>(m), base(boost::get<JointDataRUBY>(d)));
    default:
      return fn(boost::get<JointModelRUBZ>(m), base(boost::get<JointDataRUBZ>(d)));
    }
  }

  // Pinocchio's data plus the RNEA's own accelerations and forces (the ABA keeps its in data.a_gf, data.f).
  struct SharedPass
  {
    std::vector<int> kinds; // per joint 1..njoints-1, kernel.cpp's kind codes
    PINOCCHIO_ALIGNED_STD_VECTOR(pinocchio::Motion) a;
    PINOCCHIO_ALIGNED_STD_VECTOR(pinocchio::Force) f;

    SharedPass(const Model & model, std::vector<int> k)
    : kinds(std::move(k))
    , a(static_cast<std::size_t>(model.njoints))
    , f(static_cast<std::size_t>(model.njoints))
    {
    }

    // ABA's first pass (AbaLocalConventionForwardStep1); with a_cmd, RNEA's forward step interleaved
    // (RneaForwardStep: the same liMi, v, h and v x* h, then its own a and f). With for_crba, CRBA's forward step
    // (CrbaLocalConventionForwardStep: the same liMi, then Ycrb = the body inertia) in place of ABA's Yaba.
    template<bool for_crba = false, typename Q, typename V, typename A = Eigen::VectorXd>
    void forward(const Model & model, Data & data, const Q & q, const V & v, const A * a_cmd = nullptr)
    {
      data.v[0].setZero();
      data.a_gf[0] = -model.gravity;
      data.f[0].setZero();
      a[0] = -model.gravity;
      for (int i = 1; i < model.njoints; ++i)
      {
        with_joint(kinds[i - 1], model.joints[i], data.joints[i], [&](const auto & jm, auto & jd) {
          const auto parent = model.parents[i];
          jm.calc(jd.derived(), q, v);
          data.liMi[i] = model.jointPlacements[i] * jd.M();
          data.v[i] = jd.v();
          if (parent > 0)
            data.v[i] += data.liMi[i].actInv(data.v[parent]);
          data.a_gf[i] = jd.c() + (data.v[i] ^ jd.v());
          if constexpr (for_crba)
            data.Ycrb[i] = model.inertias[i];
          else
            data.Yaba[i] = model.inertias[i].matrix();
          data.h[i] = model.inertias[i] * data.v[i];
          data.f[i] = data.v[i].cross(data.h[i]);
          if (a_cmd)
          {
            a[i] = data.a_gf[i];
            a[i] += jd.S() * jm.JointMappedVelocitySelector(*a_cmd);
            a[i] += data.liMi[i].actInv(a[parent]);
            model.inertias[i].__mult__(a[i], f[i]);
            f[i] += data.f[i]; // RNEA adds v x* h, computed by the very same expression above
          }
        });
      }
    }

    struct NoStep
    {
      template<typename JM, typename JD>
      void operator()(const JM &, JD &) const
      {
      }
    };

    // RNEA's backward pass (RneaBackwardStep) and the rotor inertia after forward(..., &a_cmd): the torques
    // into data.tau. `also(jm, jd)`: another algorithm's backward step at each joint, after RNEA's.
    template<typename A, typename Also = NoStep>
    const Eigen::VectorXd & rnea_backward(const Model & model, Data & data, const A & a_cmd, Also && also = {})
    {
      data.tau.setZero();
      for (int i = model.njoints - 1; i > 0; --i)
      {
        with_joint(kinds[i - 1], model.joints[i], data.joints[i], [&](const auto & jm, auto & jd) {
          const auto parent = model.parents[i];
          jm.JointMappedVelocitySelector(data.tau) += jd.S().transpose() * f[i];
          if (parent > 0)
            f[parent] += data.liMi[i].act(f[i]);
          also(jm, jd);
        });
      }
      data.tau.array() += model.armature.array() * a_cmd.array();
      return data.tau;
    }

    // CRBA (LOCAL convention: M's upper triangle, as pinocchio::crba fills it) and RNEA(q, v, a_cmd) on one forward
    // sweep: crbaLocalConvention's two passes and rnea's, their backward steps interleaved joint by joint (each
    // touches only its own outputs: Ycrb, Fcrb, M; f, tau), then both armature terms. M (upper) and data.tau equal
    // pin.crba's and pin.rnea's bit for bit (tests/test_native_structured.py). Returns data.M.
    template<typename Q, typename V, typename A>
    const Eigen::MatrixXd & crba_rnea(const Model & model, Data & data, const Q & q, const V & v, const A & a_cmd)
    {
      using CrbaBackward = pinocchio::impl::CrbaLocalConventionBackwardStep<double, 0,
        pinocchio::JointCollectionDefaultTpl>;
      forward<true>(model, data, q, v, &a_cmd);
      rnea_backward(model, data, a_cmd, [&](const auto & jm, auto & jd) {
        CrbaBackward::algo_impl(jm, jd, model, data);
      });
      data.M.diagonal() += model.armature;
      return data.M;
    }

    // ABA's backward pass and second forward pass (AbaLocalConventionBackwardStep, ForwardStep2 up to ddq)
    // after forward(): the accelerations into data.ddq. ForwardStep2's body accelerations and forces and the
    // final force sweep are not computed: they do not enter ddq.
    template<typename T>
    const Eigen::VectorXd & aba_rest(const Model & model, Data & data, const T & tau)
    {
      data.u = tau;
      for (int i = model.njoints - 1; i > 0; --i)
      {
        with_joint(kinds[i - 1], model.joints[i], data.joints[i], [&](const auto & jm, auto & jd) {
          const auto parent = model.parents[i];
          auto & Ia = data.Yaba[i];
          jm.jointVelocitySelector(data.u) -= jd.S().transpose() * data.f[i];
          jm.calc_aba(jd.derived(), jm.jointVelocitySelector(model.armature), Ia, parent > 0);
          if (parent > 0)
          {
            auto & pa = data.f[i];
            pa.toVector().noalias() += Ia * data.a_gf[i].toVector() + jd.UDinv() * jm.jointVelocitySelector(data.u);
            data.Yaba[parent] += pinocchio::impl::internal::SE3actOn<double>::run(data.liMi[i], Ia);
            data.f[parent] += data.liMi[i].act(pa);
          }
        });
      }
      for (int i = 1; i < model.njoints; ++i)
      {
        with_joint(kinds[i - 1], model.joints[i], data.joints[i], [&](const auto & jm, auto & jd) {
          const auto parent = model.parents[i];
          data.a_gf[i] += data.liMi[i].actInv(data.a_gf[parent]);
          jm.jointVelocitySelector(data.ddq).noalias() =
            jd.Dinv() * jm.jointVelocitySelector(data.u) - jd.UDinv().transpose() * data.a_gf[i].toVector();
          data.a_gf[i] += jd.S() * jm.jointVelocitySelector(data.ddq);
        });
      }
      return data.ddq;
    }
  };
} // namespace mmpc
