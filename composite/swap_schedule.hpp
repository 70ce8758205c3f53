#pragma once
/// @brief SwapSchedule: who exchanges which part of the pixel range with whom, per round.
///
/// The DIY "swap partners" model: a small value asked per round, shared by
/// direct send (one round, k = P), binary swap (k = 2 per round, with folding)
/// and radix-k (any k vector). Ranks that fold send their whole range to the
/// rank just below them first; the remaining ranks are the members, numbered
/// in rank order, and member m has one mixed-radix digit per round (round 0
/// least significant). In round r each group of k(r) members that differ only
/// in digit r splits its current range into k(r) parts and member with digit
/// j keeps part j. Every group then holds fragments of a contiguous block of
/// ranks, ordered by digit, which is what makes "lower rank wins ties" exact.
#include <cstddef>
#include <span>
#include <utility>
#include <vector>

namespace cinesched {

class SwapSchedule {
 public:
  /// `ranks` ranks, `folded` pairs (from, into = from - 1) folded first, then
  /// rounds of the given group sizes, whose product must equal the number of
  /// members; throws std::invalid_argument otherwise.
  SwapSchedule(int ranks, std::vector<int> folded_from, std::vector<int> k);

  int ranks() const { return ranks_; }
  int members() const { return int(member_rank_.size()); }
  int rounds() const { return int(k_.size()); }
  int k(int round) const { return k_[round]; }
  std::span<const int> k_vector() const { return k_; }

  /// Member index of `rank`, or -1 if it folds away before round 0.
  int member(int rank) const { return rank_member_[rank]; }
  int rank_of(int member) const { return member_rank_[member]; }
  /// The rank that `rank` folds into, or -1.
  int folds_into(int rank) const;
  /// The rank that folds into `rank`, or -1.
  int folded_into_me(int rank) const;

  int digit(int member, int round) const;
  /// Member of `member`'s group in `round` whose digit is j.
  int partner(int member, int round, int j) const;
  /// Index of `member`'s final part when the range is cut into members() parts
  /// in the order the rounds nest (round 0 cuts coarsest).
  int slot(int member) const;

  /// Part j of k of the range [begin, end): near-equal contiguous parts.
  static std::pair<std::size_t, std::size_t> part(std::size_t begin, std::size_t end, int j, int k);
  /// The range member `member` holds after all rounds, out of [0, total).
  std::pair<std::size_t, std::size_t> final_range(int member, std::size_t total) const;

 private:
  int ranks_;
  std::vector<int> k_;
  std::vector<int> stride_;  // product of k over earlier rounds
  std::vector<int> member_rank_;
  std::vector<int> rank_member_;
  std::vector<int> folds_into_;
};

/// Group sizes for radix-k: `k` itself if it has several values (their product
/// must be `ranks`); a single target value t (or none: IceT's default 8)
/// factors `ranks` as IceT does, each factor the divisor nearest t. Throws
/// std::invalid_argument for a wrong product or a value below 2.
std::vector<int> radix_k_factors(int ranks, std::span<const int> k);

}  // namespace cinesched
