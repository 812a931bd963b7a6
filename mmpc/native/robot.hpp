// The kernel's copy of a robot: Pinocchio's model and data, the shared sweep's buffers, and the calls into the
// compiled instantiations of libpinocchio_default (mmpc/native/kernel.cpp, base_step.hpp).

#pragma once

#include <pinocchio/multibody.hpp>
#include <pinocchio/algorithm/aba.hpp>
#include <pinocchio/algorithm/crba.hpp>
#include <pinocchio/algorithm/rnea.hpp>

#include "shared_pass.hpp"

#include <vector>

namespace mmpc
{
  using Model = pinocchio::Model;
  using Data = pinocchio::Data;
  using VectorXd = Eigen::VectorXd;
  using CRef = Eigen::Ref<const VectorXd>;
  using CMap = Eigen::Map<const VectorXd>;
  using Map = Eigen::Map<VectorXd>;

  struct Robot
  {
    Model model;
    Data data;
    mmpc::SharedPass pass;
    Robot(const Model & m, std::vector<int> kinds)
    : model(m)
    , data(m)
    , pass(m, std::move(kinds))
    {
    }
  };

  // The compiled instantiations of libpinocchio_default take Eigen::Ref<const VectorXd> arguments; aba in
  // the LOCAL convention, pin.aba's default, so that results are pin.aba's bit for bit.
  inline const VectorXd & rnea(Robot & r, const CRef & q, const CRef & v, const CRef & a)
  {
    return pinocchio::rnea<double, 0, pinocchio::JointCollectionDefaultTpl, CRef, CRef, CRef>(
      r.model, r.data, q, v, a);
  }

  inline const VectorXd & aba(Robot & r, const CRef & q, const CRef & v, const CRef & tau)
  {
    return pinocchio::aba<double, 0, pinocchio::JointCollectionDefaultTpl, CRef, CRef, CRef>(
      r.model, r.data, q, v, tau, pinocchio::Convention::LOCAL);
  }

  // ABA in the WORLD convention: what pin.abaInParallel runs (the batched loop's RK4 stages).
  inline const VectorXd & aba_world(Robot & r, const CRef & q, const CRef & v, const CRef & tau)
  {
    return pinocchio::aba<double, 0, pinocchio::JointCollectionDefaultTpl, CRef, CRef, CRef>(
      r.model, r.data, q, v, tau, pinocchio::Convention::WORLD);
  }

  // M(q) with both triangles (the library fills the upper one; pin.crba's binding mirrors it the same way).
  inline const Eigen::MatrixXd & crba(Robot & r, const CRef & q)
  {
    pinocchio::crba<double, 0, pinocchio::JointCollectionDefaultTpl, CRef>(
      r.model, r.data, q, pinocchio::Convention::LOCAL);
    r.data.M.triangularView<Eigen::StrictlyLower>() = r.data.M.transpose().triangularView<Eigen::StrictlyLower>();
    return r.data.M;
  }

  // ABA in one call of shared_pass.hpp: pin.aba's ddq bit for bit, without the outputs a simulation never reads.
  template<typename T>
  inline const VectorXd & aba_lean(Robot & r, const CRef & q, const CRef & v, const T & tau)
  {
    r.pass.forward(r.model, r.data, q, v);
    return r.pass.aba_rest(r.model, r.data, tau);
  }
} // namespace mmpc
