// The kernel's copy of a robot: Pinocchio's model and data, the shared sweep's buffers, and the calls into the
// compiled instantiations of libpinocchio_default (mmpc/native/kernel.cpp, base_step.hpp).

#pragma once

#include <pinocchio/multibody.hpp>
#include <pinocchio/algorithm/aba.hpp>
#include <pinocchio/algorithm/crba.hpp>
#include <pinocchio/algorithm/rnea.hpp>

#include <Eigen/Cholesky>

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

  // The work arrays of a base's reduced dynamics and step (base_step.hpp), sized at first use: no allocation per
  // step. S's non-zero pattern by column (rows[start[j]] .. rows[start[j + 1] - 1], ascending).
  struct BaseWork
  {
    Eigen::MatrixXd MS, Mb, L;
    VectorXd q0, acc, Vb, rhs, dq1, dq2, dq3, dq4, dw1, dw2, dw3, dw4, qs, qn, wn, ws, dv;
    Eigen::LLT<Eigen::MatrixXd> llt;
    std::vector<int> start, rows;
    int nq = -1, nv = -1, m = -1;
    void size(int nq_, int nv_, int m_)
    {
      if (nq_ == nq && nv_ == nv && m_ == m)
        return;
      nq = nq_, nv = nv_, m = m_;
      MS.resize(nv, m);
      Mb.resize(m, m);
      L.resize(m, m);
      for (VectorXd * x : {&acc, &dq1, &dq2, &dq3, &dq4, &dv})
        x->resize(nv);
      for (VectorXd * x : {&Vb, &rhs, &dw1, &dw2, &dw3, &dw4, &wn, &ws})
        x->resize(m);
      q0.resize(nq);
      qs.resize(nq);
      qn.resize(nq);
      llt = Eigen::LLT<Eigen::MatrixXd>(m);
      start.reserve(static_cast<size_t>(m) + 1);
      rows.reserve(static_cast<size_t>(nv) * m);
    }
  };

  struct Robot
  {
    Model model;
    Data data;
    mmpc::SharedPass pass;
    BaseWork base;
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

  // M(q)'s upper triangle, as the library fills it (the lower one is left as it was).
  inline const Eigen::MatrixXd & crba_upper(Robot & r, const CRef & q)
  {
    return pinocchio::crba<double, 0, pinocchio::JointCollectionDefaultTpl, CRef>(
      r.model, r.data, q, pinocchio::Convention::LOCAL);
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
