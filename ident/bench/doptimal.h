#pragma once
// D-optimal selection of design rows from a candidate set (exact design, replicates allowed).
//
// Candidate i contributes the row F_b.row(i) to each information block b (one block per fitted
// component the row informs). The chosen multiset S of n candidates maximises
//   sum_b log det(sum_{i in S} f_bi f_bi^T).
// Method: greedy sequential construction (each step adds the candidate with the largest
// sum_b log(1 + f^T M_b^-1 f), from a tiny ridge), then modified Fedorov exchange passes
// (remove one row, add the best candidate, keep the swap when the criterion rises) until a
// pass improves nothing. Inverses are refreshed from scratch every pass.
#include <Eigen/Core>
#include <cstdint>
#include <string>
#include <vector>

namespace flt {

bool DOptimalSelect(const std::vector<Eigen::MatrixXd>& blocks, int n, std::vector<int>* chosen, std::string* error);

// Per-coefficient variance over sigma^2 (diag of the inverse information) of the rows
// `rows` (indices into the blocks; repeats allowed), block after block, and the summed log det.
// False when an information matrix is singular.
bool DesignVariance(const std::vector<Eigen::MatrixXd>& blocks, const std::vector<int>& rows, std::vector<double>* var,
                    double* log_det);

}  // namespace flt
