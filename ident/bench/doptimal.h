#pragma once
// Optimal selection of design rows from a candidate set (exact design, replicates allowed).
//
// Candidate i contributes the row F_b.row(i) to each information block b (one block per fitted
// component the row informs). The chosen multiset S of n candidates maximises
//   D: sum_b log det(M_b),  M_b = sum_{i in S} f_bi f_bi^T   (generalised variance), or
//   A: -sum_b trace(M_b^-1)                                   (the mean coefficient variance).
// D-optimal designs favour the envelope's corners (best det, but the intercept and the pure
// quadratic terms get larger variances); A-optimal ones minimise the average variance.
// Method: greedy sequential construction from a tiny ridge (each step adds the candidate that
// improves the criterion most, by the rank-one update formulas), then modified Fedorov
// exchange passes (remove one row, add the best candidate, keep the swap when the criterion
// improves) until a pass improves nothing. Inverses are refreshed from scratch every pass.
#include <Eigen/Core>
#include <cstdint>
#include <string>
#include <vector>

namespace flt {

enum class Criterion { kD, kA };
bool OptimalSelect(const std::vector<Eigen::MatrixXd>& blocks, int n, Criterion crit, std::vector<int>* chosen,
                   std::string* error);

// Per-coefficient variance over sigma^2 (diag of the inverse information) of the rows
// `rows` (indices into the blocks; repeats allowed), block after block, and the summed log det.
// False when an information matrix is singular.
bool DesignVariance(const std::vector<Eigen::MatrixXd>& blocks, const std::vector<int>& rows, std::vector<double>* var,
                    double* log_det);

}  // namespace flt
