#include "composite/swap_schedule.hpp"

#include <algorithm>
#include <stdexcept>
#include <string>

namespace cinesched {

SwapSchedule::SwapSchedule(int ranks, std::vector<int> folded_from, std::vector<int> k)
    : ranks_(ranks), k_(std::move(k)), rank_member_(ranks, -1), folds_into_(ranks, -1) {
  if (ranks < 1) throw std::invalid_argument("swap schedule needs at least one rank");
  for (int from : folded_from) {
    if (from < 1 || from >= ranks || folds_into_[from] >= 0 || folds_into_[from - 1] >= 0) {
      throw std::invalid_argument("swap schedule: bad fold of rank " + std::to_string(from));
    }
    folds_into_[from] = from - 1;
  }
  for (int r = 0; r < ranks; ++r) {
    if (folds_into_[r] >= 0) continue;
    rank_member_[r] = int(member_rank_.size());
    member_rank_.push_back(r);
  }
  long product = 1;
  for (int kr : k_) {
    if (kr < 2) throw std::invalid_argument("swap schedule: group size below 2");
    stride_.push_back(int(product));
    product *= kr;
  }
  if (product != long(member_rank_.size())) {
    throw std::invalid_argument("swap schedule: product of group sizes " + std::to_string(product) +
                                " differs from the " + std::to_string(member_rank_.size()) +
                                " members");
  }
}

int SwapSchedule::folds_into(int rank) const { return folds_into_[rank]; }

int SwapSchedule::folded_into_me(int rank) const {
  return rank + 1 < ranks_ && folds_into_[rank + 1] == rank ? rank + 1 : -1;
}

int SwapSchedule::digit(int member, int round) const {
  return (member / stride_[round]) % k_[round];
}

int SwapSchedule::partner(int member, int round, int j) const {
  return member + (j - digit(member, round)) * stride_[round];
}

int SwapSchedule::slot(int member) const {
  int s = 0;
  for (int r = 0; r < rounds(); ++r) s = s * k_[r] + digit(member, r);
  return s;
}

std::pair<std::size_t, std::size_t> SwapSchedule::part(std::size_t begin, std::size_t end, int j,
                                                       int k) {
  const std::size_t n = end - begin;
  return {begin + n * std::size_t(j) / std::size_t(k),
          begin + n * std::size_t(j + 1) / std::size_t(k)};
}

std::pair<std::size_t, std::size_t> SwapSchedule::final_range(int member, std::size_t total) const {
  std::pair<std::size_t, std::size_t> range{0, total};
  for (int r = 0; r < rounds(); ++r) {
    range = part(range.first, range.second, digit(member, r), k_[r]);
  }
  return range;
}

std::vector<int> radix_k_factors(int ranks, std::span<const int> k) {
  for (int v : k) {
    if (v < 2) throw std::invalid_argument("radix-k: k values must be at least 2");
  }
  if (k.size() > 1) {
    long product = 1;
    for (int v : k) product *= v;
    if (product != ranks) {
      throw std::invalid_argument("radix-k: the product of the k vector is " +
                                  std::to_string(product) + ", not the " + std::to_string(ranks) +
                                  " ranks");
    }
    return {k.begin(), k.end()};
  }
  const int target = k.empty() ? 8 : k.front();
  std::vector<int> factors;
  int rest = ranks;
  while (rest > 1) {
    // IceT's choice: the divisor nearest the target (the lower one first on
    // equal distance) within [2, 2 target), else the smallest divisor above
    // that, else the prime itself (one direct-send round of all members).
    int f = 0;
    for (int delta = 0; f == 0 && delta < target; ++delta) {
      if (target - delta >= 2 && rest % (target - delta) == 0) {
        f = target - delta;
      } else if (delta > 0 && target + delta < 2 * target && rest % (target + delta) == 0) {
        f = target + delta;
      }
    }
    for (int d = 2 * target; f == 0 && long(d) * d <= rest; ++d) {
      if (rest % d == 0) f = d;
    }
    if (f == 0) f = rest;
    factors.push_back(f);
    rest /= f;
  }
  return factors;
}

}  // namespace cinesched
