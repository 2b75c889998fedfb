#include "components/place_recognition/visual_vocabulary.hpp"

#include <algorithm>
#include <cmath>

namespace modslam {

// A merge over the two word-sorted vectors, as DBoW2's L1 scoring does: only words present in both
// contribute, since for L1-normalised vectors 1 - 0.5 * |a - b|_1 = 0.5 * sum over common words of
// (|a_w| + |b_w| - |a_w - b_w|).
double bowScore(const BowVector& a, const BowVector& b) {
  double common = 0;
  auto ia = a.begin();
  auto ib = b.begin();
  while (ia != a.end() && ib != b.end()) {
    if (ia->first < ib->first) {
      ++ia;
    } else if (ib->first < ia->first) {
      ++ib;
    } else {
      const double va = ia->second;
      const double vb = ib->second;
      common += std::abs(va) + std::abs(vb) - std::abs(va - vb);
      ++ia;
      ++ib;
    }
  }
  return 0.5 * common;
}

BowVector tfIdfBag(std::vector<std::uint32_t> words, const std::function<double(std::uint32_t)>& idf) {
  std::sort(words.begin(), words.end());
  BowVector bow;
  double total = 0;
  for (std::size_t i = 0; i < words.size();) {
    std::size_t j = i;
    while (j < words.size() && words[j] == words[i])
      ++j;
    const double weight = double(j - i) * idf(words[i]);
    if (weight > 0) {
      bow.emplace_back(WordId(words[i]), static_cast<float>(weight));
      total += weight;
    }
    i = j;
  }
  for (auto& entry : bow)
    entry.second = static_cast<float>(entry.second / total);
  return bow;
}

}  // namespace modslam
