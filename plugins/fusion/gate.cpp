// SPDX-License-Identifier: Apache-2.0
#include "fusion/gate.hpp"

#include <cassert>
#include <cmath>

#include "fusion/chi_square.hpp"

namespace furrow::fusion {

bool NoGate::accept(const GateQuery& /*query*/) const { return true; }

ChiSquareGate::ChiSquareGate(double probability) : probability_(probability) {
  assert(probability > 0.0 && probability < 1.0);
  for (int dof = 1; dof <= kMaxDof; ++dof) {
    thresholds_[dof - 1] = chi_square_quantile(probability, dof);
  }
}

bool ChiSquareGate::accept(const GateQuery& query) const {
  if (query.dof < 1 || query.dof > kMaxDof) return false;
  // NaN compares false: a NaN NIS is rejected.
  return query.nis <= thresholds_[query.dof - 1];
}

MahalanobisGate::MahalanobisGate(double max_distance) : max_distance_(max_distance) {
  assert(max_distance > 0.0);
}

bool MahalanobisGate::accept(const GateQuery& query) const {
  return query.nis >= 0.0 && std::sqrt(query.nis) <= max_distance_;
}

RangeResidualGate::RangeResidualGate(double max_residual) : max_residual_(max_residual) {
  assert(max_residual > 0.0);
}

bool RangeResidualGate::accept(const GateQuery& query) const {
  return std::fabs(query.innovation(0)) <= max_residual_;
}

std::string GateOptions::validate() const {
  std::string errors;
  switch (kind) {
    case GateKind::kNone:
      break;
    case GateKind::kChiSquare:
      if (!(probability > 0.0 && probability < 1.0)) {
        errors += "gate probability must be in (0, 1)\n";
      }
      break;
    case GateKind::kMahalanobis:
      if (!(max_mahalanobis_distance > 0.0) || std::isinf(max_mahalanobis_distance)) {
        errors += "gate max_mahalanobis_distance must be finite and > 0\n";
      }
      break;
    case GateKind::kRangeResidual:
      if (!(max_range_residual > 0.0) || std::isinf(max_range_residual)) {
        errors += "gate max_range_residual must be finite and > 0\n";
      }
      break;
  }
  return errors;
}

std::shared_ptr<const Gate> make_gate(const GateOptions& options) {
  assert(options.validate().empty());
  switch (options.kind) {
    case GateKind::kNone:
      return std::make_shared<NoGate>();
    case GateKind::kChiSquare:
      return std::make_shared<ChiSquareGate>(options.probability);
    case GateKind::kMahalanobis:
      return std::make_shared<MahalanobisGate>(options.max_mahalanobis_distance);
    case GateKind::kRangeResidual:
      return std::make_shared<RangeResidualGate>(options.max_range_residual);
  }
  return std::make_shared<NoGate>();
}

bool parse_gate_kind(std::string_view name, GateKind* kind) {
  if (name == "none") {
    *kind = GateKind::kNone;
  } else if (name == "chi_square") {
    *kind = GateKind::kChiSquare;
  } else if (name == "mahalanobis") {
    *kind = GateKind::kMahalanobis;
  } else if (name == "range_residual" || name == "range") {
    *kind = GateKind::kRangeResidual;
  } else {
    return false;
  }
  return true;
}

}  // namespace furrow::fusion
