#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <filesystem>
#include <fstream>
#include <random>
#include <set>
#include <sstream>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "components/features/orb_descriptor.hpp"
#include "components/place_recognition/hierarchical_vocabulary.hpp"
#include "components/place_recognition/incremental_vocabulary.hpp"
#include "components/place_recognition/visual_vocabulary.hpp"
#include "components/place_recognition/vocabulary_training.hpp"
#include "core/composition/component_registry.hpp"
#include "core/composition/composition.hpp"

namespace modslam {
namespace {

const std::filesystem::path kSmallVocabulary =
    std::filesystem::path(MODSLAM_SHARED_DATA_DIR) / "dbow2_small_vocab" / "kimera_small_voc_orb_k9L3.yml.gz";

cv::Mat randomDescriptors(int rows, std::mt19937& rng) {
  cv::Mat d(rows, kOrbDescriptorBytes, CV_8UC1);
  for (int r = 0; r < rows; ++r)
    for (int c = 0; c < kOrbDescriptorBytes; ++c)
      d.at<std::uint8_t>(r, c) = static_cast<std::uint8_t>(rng() & 0xff);
  return d;
}

// A copy of row `row` of `d` with `flips` distinct random bits flipped.
cv::Mat flipped(const cv::Mat& d, int row, int flips, std::mt19937& rng) {
  cv::Mat out = d.row(row).clone();
  std::vector<int> bits(256);
  for (int i = 0; i < 256; ++i)
    bits[i] = i;
  std::shuffle(bits.begin(), bits.end(), rng);
  for (int i = 0; i < flips; ++i)
    out.at<std::uint8_t>(0, bits[i] / 8) ^= std::uint8_t(1u << (bits[i] % 8));
  return out;
}

FeatureSet featureSet(const cv::Mat& descriptors) {
  FeatureSet f;
  f.descriptor_kind = kOrbDescriptorKind;
  f.keypoints.resize(descriptors.rows);
  f.descriptors = descriptors.clone();
  return f;
}

std::filesystem::path scratchFile(const std::string& name) {
  const auto dir = std::filesystem::temp_directory_path() / "modslam_vocabulary_test";
  std::filesystem::create_directories(dir);
  return dir / name;
}

std::string readText(const std::filesystem::path& file) {
  std::ifstream in(file, std::ios::binary);
  std::stringstream s;
  s << in.rdbuf();
  return s.str();
}

void writeText(const std::filesystem::path& file, const std::string& text) {
  std::ofstream(file, std::ios::binary | std::ios::trunc) << text;
}

// The message of the runtime_error loading `file` throws ("" if it loads).
std::string loadError(const std::filesystem::path& file) {
  try {
    HierarchicalVocabulary vocabulary(file);
  } catch (const std::runtime_error& e) {
    return e.what();
  }
  return "";
}

HierarchicalVocabulary smallTrainedVocabulary() {
  std::mt19937 rng(7);
  std::vector<cv::Mat> images;
  for (int i = 0; i < 20; ++i)
    images.push_back(randomDescriptors(100, rng));
  return trainVocabulary(images, VocabularyTrainingOptions{5, 3, 3, 10});
}

// --- bowScore -------------------------------------------------------------------------------------------

TEST(BowScore, IdenticalIsOneDisjointIsZeroAndSymmetric) {
  const BowVector a{{WordId(1), 0.25f}, {WordId(4), 0.5f}, {WordId(9), 0.25f}};
  const BowVector b{{WordId(2), 0.5f}, {WordId(3), 0.5f}};
  const BowVector c{{WordId(4), 0.5f}, {WordId(7), 0.5f}};
  EXPECT_NEAR(bowScore(a, a), 1.0, 1e-9);
  EXPECT_NEAR(bowScore(a, b), 0.0, 1e-9);
  EXPECT_NEAR(bowScore(a, c), 0.5, 1e-9);  // 1 - 0.5 * (0.25 + 0 + 0.25 + 0.5)
  EXPECT_DOUBLE_EQ(bowScore(a, c), bowScore(c, a));
  EXPECT_EQ(bowScore(a, {}), 0.0);
}

TEST(BowScore, EqualsOneMinusHalfTheL1DistanceOfRandomVectors) {
  std::mt19937 rng(3);
  for (int trial = 0; trial < 20; ++trial) {
    std::vector<double> dense_a(50, 0), dense_b(50, 0);
    for (int w = 0; w < 50; ++w) {
      if (rng() % 3 == 0) dense_a[w] = 1 + rng() % 10;
      if (rng() % 3 == 0) dense_b[w] = 1 + rng() % 10;
    }
    const auto sparse = [](std::vector<double>& dense) {
      double total = 0;
      for (const double v : dense)
        total += v;
      BowVector out;
      for (std::size_t w = 0; w < dense.size(); ++w)
        if (dense[w] > 0) out.emplace_back(WordId(w), static_cast<float>(dense[w] / total));
      for (auto& v : dense)
        v /= total;
      return out;
    };
    const BowVector a = sparse(dense_a);
    const BowVector b = sparse(dense_b);
    double l1 = 0;
    for (int w = 0; w < 50; ++w)
      l1 += std::abs(dense_a[w] - dense_b[w]);
    EXPECT_NEAR(bowScore(a, b), 1 - 0.5 * l1, 1e-6);
    EXPECT_NEAR(bowScore(a, b), bowScore(b, a), 1e-12);
  }
}

// --- HierarchicalVocabulary -------------------------------------------------------------------------------

TEST(HierarchicalVocabulary, LoadsTheSharedDbow2SmallVocabulary) {
  if (!std::filesystem::exists(kSmallVocabulary))
    GTEST_SKIP() << "shared DBoW2 vocabulary absent: " << kSmallVocabulary
                 << " (set MODSLAM_SHARED_DATA_DIR)";
  HierarchicalVocabulary vocabulary(kSmallVocabulary);
  // The README says 691; the file has 692 leaves and words (ids 0..691).
  EXPECT_EQ(vocabulary.wordCount(), 692u);
  EXPECT_EQ(vocabulary.branching(), 9);
  EXPECT_EQ(vocabulary.levels(), 3);
  EXPECT_NE(vocabulary.description().find("692 words"), std::string::npos);

  std::mt19937 rng(1);
  const FeatureSet features = featureSet(randomDescriptors(500, rng));
  const FeatureSet with_words = vocabulary.extract(features);
  ASSERT_EQ(with_words.words.size(), 500u);
  for (const WordId w : with_words.words) {
    ASSERT_TRUE(w.valid());
    EXPECT_LT(w.value, 691u);
  }
  const BowVector bow = vocabulary.bagOfWords(with_words);
  ASSERT_FALSE(bow.empty());
  double total = 0;
  for (std::size_t i = 0; i < bow.size(); ++i) {
    total += bow[i].second;
    EXPECT_GT(bow[i].second, 0);
    if (i > 0) {
      EXPECT_LT(bow[i - 1].first, bow[i].first);
    }
  }
  EXPECT_NEAR(total, 1.0, 1e-5);
  EXPECT_NEAR(bowScore(bow, bow), 1.0, 1e-5);
}

TEST(HierarchicalVocabulary, SharedVocabularyConvertsToTextWithTheSameWords) {
  if (!std::filesystem::exists(kSmallVocabulary))
    GTEST_SKIP() << "shared DBoW2 vocabulary absent: " << kSmallVocabulary
                 << " (set MODSLAM_SHARED_DATA_DIR)";
  HierarchicalVocabulary yaml(kSmallVocabulary);
  const auto file = scratchFile("small_voc.txt");
  yaml.save(file);
  HierarchicalVocabulary text(file);
  EXPECT_EQ(text.wordCount(), yaml.wordCount());
  std::mt19937 rng(2);
  const FeatureSet features = featureSet(randomDescriptors(2000, rng));
  EXPECT_EQ(text.extract(features).words, yaml.extract(features).words);
  for (std::uint64_t w = 0; w < yaml.wordCount(); ++w)
    EXPECT_EQ(text.wordWeight(WordId(w)), yaml.wordWeight(WordId(w)));
}

TEST(HierarchicalVocabulary, TextSaveAndLoadKeepsWordsAndWeights) {
  HierarchicalVocabulary trained = smallTrainedVocabulary();
  const auto file = scratchFile("round_trip.txt");
  trained.save(file);
  HierarchicalVocabulary loaded(file);
  EXPECT_EQ(loaded.branching(), 5);
  EXPECT_EQ(loaded.levels(), 3);
  ASSERT_EQ(loaded.wordCount(), trained.wordCount());
  for (std::uint64_t w = 0; w < trained.wordCount(); ++w)
    ASSERT_EQ(loaded.wordWeight(WordId(w)), trained.wordWeight(WordId(w)));
  std::mt19937 rng(5);
  const FeatureSet features = featureSet(randomDescriptors(3000, rng));
  const FeatureSet a = trained.extract(features);
  const FeatureSet b = loaded.extract(features);
  EXPECT_EQ(a.words, b.words);
  EXPECT_EQ(trained.bagOfWords(a), loaded.bagOfWords(b));
  // The header is ORB-SLAM2's: k L scoring weighting.
  EXPECT_EQ(readText(file).substr(0, 8), "5 3 0 0\n");
}

TEST(HierarchicalVocabulary, RejectsBrokenTextFilesNamingFileAndLine) {
  const auto good = scratchFile("good.txt");
  smallTrainedVocabulary().save(good);
  const std::string text = readText(good);
  ASSERT_EQ(loadError(good), "");
  std::vector<std::string> lines;
  {
    std::stringstream s(text);
    std::string line;
    while (std::getline(s, line))
      lines.push_back(line);
  }
  ASSERT_GT(lines.size(), 10u);
  const auto join = [](const std::vector<std::string>& ls) {
    std::string out;
    for (const auto& l : ls)
      out += l + "\n";
    return out;
  };
  const auto expectRejected = [](const std::string& name, const std::string& content,
                                 const std::vector<std::string>& fragments) {
    const auto file = scratchFile(name);
    writeText(file, content);
    const std::string message = loadError(file);
    ASSERT_FALSE(message.empty()) << name << " was accepted";
    EXPECT_NE(message.find(file.string()), std::string::npos) << message;
    for (const auto& fragment : fragments)
      EXPECT_NE(message.find(fragment), std::string::npos) << "'" << fragment << "' not in: " << message;
  };

  expectRejected("empty.txt", "", {"empty"});
  expectRejected("header_only.txt", "5 3 0 0\n", {"no words"});
  expectRejected("bad_header.txt", "5 three 0 0\n" + join({lines.begin() + 1, lines.end()}),
                 {"line 1", "header"});
  expectRejected("l2_scoring.txt", "5 3 1 0\n" + join({lines.begin() + 1, lines.end()}),
                 {"scoringType 1", "not supported"});
  {
    std::size_t line10 = 0;  // offset of line 10's first character
    for (int i = 0; i < 9; ++i)
      line10 = text.find('\n', line10) + 1;
    expectRejected("truncated_mid_line.txt", text.substr(0, line10 + 15), {"line 10", "expected 35 fields"});
  }
  {
    auto ls = lines;
    ls[4] = "this line is garbage";
    expectRejected("garbage.txt", join(ls), {"line 5", "expected 35 fields"});
  }
  {
    auto ls = lines;
    ls[3] = ls[3].substr(0, ls[3].rfind(' '));  // drop the weight: 34 fields, as a 31-byte descriptor would
    ls[3] = ls[3].substr(0, ls[3].rfind(' ')) + " 0.5";
    expectRejected("short_descriptor.txt", join(ls), {"line 4", "found 34"});
  }
  {
    auto ls = lines;
    ls[6] = "9999" + ls[6].substr(ls[6].find(' '));
    expectRejected("bad_parent.txt", join(ls), {"line 7", "parent id 9999"});
  }
  {
    auto ls = lines;
    const std::size_t first_space = ls[2].find(' ');
    ls[2] = ls[2].substr(0, first_space + 1) + "0 300" + ls[2].substr(ls[2].find(' ', first_space + 3));
    expectRejected("byte_out_of_range.txt", join(ls), {"line 3", "descriptor byte 0 '300'"});
  }
  {
    // Cut at a line boundary: inner nodes declared before their children are left without any.
    const std::vector<std::string> head(lines.begin(), lines.begin() + lines.size() / 3);
    expectRejected("truncated_at_line.txt", join(head), {"without children"});
  }
  {
    const auto missing = scratchFile("does_not_exist.txt");
    std::filesystem::remove(missing);
    const std::string message = loadError(missing);
    EXPECT_NE(message.find(missing.string()), std::string::npos) << message;
  }
}

TEST(HierarchicalVocabulary, RejectsBrokenFileStorageFiles) {
  const auto expectRejected = [](const std::string& name, const std::string& content,
                                 const std::string& fragment) {
    const auto file = scratchFile(name);
    writeText(file, content);
    const std::string message = loadError(file);
    ASSERT_FALSE(message.empty()) << name << " was accepted";
    EXPECT_NE(message.find(file.string()), std::string::npos) << message;
    EXPECT_NE(message.find(fragment), std::string::npos) << "'" << fragment << "' not in: " << message;
  };
  const std::string head =
      "%YAML:1.0\n---\nvocabulary:\n   k: 2\n   L: 1\n   scoringType: 0\n   weightingType: 0\n";
  const std::string d =
      "\"1 2 3 4 5 6 7 8 9 10 11 12 13 14 15 16 17 18 19 20 21 22 23 24 25 26 27 28 29 30 31 32\"";
  const std::string node1 = "      - { nodeId:1, parentId:0, weight:0.5, descriptor:" + d + " }\n";
  std::string ones = "\"";
  for (int b = 0; b < 32; ++b)
    ones += "255 ";
  ones += "\"";
  const std::string node2 = "      - { nodeId:2, parentId:0, weight:0.25, descriptor:" + ones + " }\n";
  const std::string words = "   words:\n      - { wordId:0, nodeId:1 }\n      - { wordId:1, nodeId:2 }\n";
  // The well-formed file loads, so each rejection below is due to its one defect.
  {
    const auto file = scratchFile("good.yml");
    writeText(file, head + "   nodes:\n" + node1 + node2 + words);
    EXPECT_EQ(loadError(file), "");
    HierarchicalVocabulary vocabulary(file);
    EXPECT_EQ(vocabulary.wordCount(), 2u);
    EXPECT_EQ(vocabulary.wordWeight(WordId(0)), 0.5);
    EXPECT_EQ(vocabulary.wordWeight(WordId(1)), 0.25);
    std::array<std::uint8_t, 32> query{};
    for (int b = 0; b < 32; ++b)
      query[b] = static_cast<std::uint8_t>(b + 1);
    EXPECT_EQ(vocabulary.quantise(query.data()), WordId(0));
    query.fill(0xf7);
    EXPECT_EQ(vocabulary.quantise(query.data()), WordId(1));
  }
  expectRejected("no_vocabulary.yml", "%YAML:1.0\n---\nsomething: 1\n", "no 'vocabulary'");
  expectRejected("no_nodes.yml", head + "   nodes: []\n   words: []\n", "no words");
  expectRejected("bad_parent.yml",
                 head + "   nodes:\n" + node1 +
                     "      - { nodeId:2, parentId:7, weight:0.5, descriptor:" + d + " }\n" + words,
                 "parentId 7");
  expectRejected("short_descriptor.yml",
                 head + "   nodes:\n" + node1 +
                     "      - { nodeId:2, parentId:0, weight:0.5, descriptor:\"1 2 3\" }\n" + words,
                 "descriptor has 3 bytes");
  expectRejected("bad_words.yml",
                 head + "   nodes:\n" + node1 + node2 +
                     "   words:\n      - { wordId:0, nodeId:2 }\n      - { wordId:1, nodeId:1 }\n",
                 "node order");
  expectRejected("not_yaml.yml", "%YAML:1.0\n---\nvocabulary: {k: [unclosed\n", "FileStorage");

  if (!std::filesystem::exists(kSmallVocabulary))
    GTEST_SKIP() << "shared DBoW2 vocabulary absent: " << kSmallVocabulary
                 << " (set MODSLAM_SHARED_DATA_DIR)";
  const std::string gz = readText(kSmallVocabulary);
  const auto truncated = scratchFile("truncated.yml.gz");
  writeText(truncated, gz.substr(0, gz.size() / 2));
  const std::string message = loadError(truncated);
  ASSERT_FALSE(message.empty()) << "a truncated .yml.gz was accepted";
  EXPECT_NE(message.find(truncated.string()), std::string::npos) << message;
}

TEST(HierarchicalVocabulary, RegistersAsDbow2VocabularyAndRequiresFile) {
  ComponentRegistry registry;
  HierarchicalVocabulary::registerWith(registry);
  auto missing = Composition::parse("loop_closing:\n  vocabulary: {component: dbow2_vocabulary}\n");
  try {
    registry.create<VisualVocabulary>(missing.slot("loop_closing", "vocabulary"));
    ADD_FAILURE() << "no file accepted";
  } catch (const ConfigError& e) {
    EXPECT_NE(std::string(e.what()).find("loop_closing.vocabulary.params.file"), std::string::npos)
        << e.what();
  }
  const auto file = scratchFile("registered.txt");
  smallTrainedVocabulary().save(file);
  auto composition =
      Composition::parse("loop_closing:\n  vocabulary: {component: dbow2_vocabulary, params: {file: \"" +
                         file.string() + "\"}}\n");
  const auto vocabulary = registry.create<VisualVocabulary>(composition.slot("loop_closing", "vocabulary"));
  EXPECT_EQ(vocabulary->wordCount(), smallTrainedVocabulary().wordCount());

  writeText(scratchFile("broken.txt"), "5 3 0 0\n");
  auto broken =
      Composition::parse("loop_closing:\n  vocabulary: {component: dbow2_vocabulary, params: {file: \"" +
                         scratchFile("broken.txt").string() + "\"}}\n");
  EXPECT_THROW(registry.create<VisualVocabulary>(broken.slot("loop_closing", "vocabulary")), ConfigError);
}

TEST(HierarchicalVocabulary, RefusesDescriptorsItDoesNotUnderstand) {
  HierarchicalVocabulary vocabulary = smallTrainedVocabulary();
  std::mt19937 rng(1);
  FeatureSet features = featureSet(randomDescriptors(3, rng));
  features.descriptor_kind = DescriptorKind{"sift128", 128, DescriptorMetric::kHamming};
  EXPECT_THROW(vocabulary.extract(features), std::invalid_argument);
  FeatureSet with_words = featureSet(randomDescriptors(1, rng));
  with_words.words = {WordId(vocabulary.wordCount())};
  EXPECT_THROW(vocabulary.bagOfWords(with_words), std::invalid_argument);
}

// --- training ---------------------------------------------------------------------------------------------

TEST(VocabularyTraining, QuantisesClusterMembersToOneWordPerCluster) {
  // Two levels of structure for k = 4, L = 2: 4 groups far apart (random centres, ~128 bits), each with 4
  // sub-centres 24 bits from the group's centre, each with 30 members within 3 bits of it.
  std::mt19937 rng(11);
  const cv::Mat groups = randomDescriptors(4, rng);
  std::vector<cv::Mat> centres;
  for (int g = 0; g < 4; ++g)
    for (int s = 0; s < 4; ++s)
      centres.push_back(flipped(groups, g, 24, rng));
  std::vector<cv::Mat> images(10);
  std::vector<std::vector<cv::Mat>> members(centres.size());
  for (std::size_t c = 0; c < centres.size(); ++c) {
    for (int m = 0; m < 30; ++m) {
      members[c].push_back(flipped(centres[c], 0, static_cast<int>(rng() % 4), rng));
      images[m % images.size()].push_back(members[c].back());
    }
  }
  HierarchicalVocabulary vocabulary = trainVocabulary(images, VocabularyTrainingOptions{4, 2, 1, 10});
  EXPECT_EQ(vocabulary.wordCount(), 16u);
  std::set<std::uint64_t> cluster_words;
  for (std::size_t c = 0; c < centres.size(); ++c) {
    const WordId word = vocabulary.quantise(members[c][0].data);
    for (const cv::Mat& member : members[c])
      EXPECT_EQ(vocabulary.quantise(member.data), word) << "cluster " << c;
    // Fresh members (never trained on) land in the same word too.
    EXPECT_EQ(vocabulary.quantise(flipped(centres[c], 0, 2, rng).data), word) << "cluster " << c;
    cluster_words.insert(word.value);
  }
  EXPECT_EQ(cluster_words.size(), centres.size());
  // Every word occurs in all 10 images (each image has 3 members of every cluster): idf 0.
  for (std::uint64_t w = 0; w < vocabulary.wordCount(); ++w)
    EXPECT_NEAR(vocabulary.wordWeight(WordId(w)), 0.0, 1e-12);
}

TEST(VocabularyTraining, IsDeterministicGivenTheSeedAndWeighsByIdf) {
  std::mt19937 rng(4);
  std::vector<cv::Mat> images;
  for (int i = 0; i < 8; ++i)
    images.push_back(randomDescriptors(60, rng));
  const VocabularyTrainingOptions options{3, 3, 42, 10};
  HierarchicalVocabulary a = trainVocabulary(images, options);
  HierarchicalVocabulary b = trainVocabulary(images, options);
  ASSERT_EQ(a.nodeCount(), b.nodeCount());
  for (std::size_t i = 0; i < a.nodeCount(); ++i) {
    EXPECT_EQ(a.nodes()[i].parent, b.nodes()[i].parent);
    EXPECT_EQ(a.nodes()[i].descriptor, b.nodes()[i].descriptor);
    EXPECT_EQ(a.nodes()[i].weight, b.nodes()[i].weight);
  }
  EXPECT_LE(a.wordCount(), 27u);
  // idf = log(N / n_w) with N = 8 images.
  std::vector<int> documents(a.wordCount(), 0);
  for (const cv::Mat& image : images) {
    std::set<std::uint64_t> seen;
    for (int r = 0; r < image.rows; ++r)
      seen.insert(a.quantise(image.ptr<std::uint8_t>(r)).value);
    for (const auto w : seen)
      ++documents[w];
  }
  for (std::uint64_t w = 0; w < a.wordCount(); ++w)
    EXPECT_NEAR(a.wordWeight(WordId(w)), std::log(8.0 / std::max(documents[w], 1)), 1e-12);

  HierarchicalVocabulary other_seed = trainVocabulary(images, VocabularyTrainingOptions{3, 3, 43, 10});
  bool differs = other_seed.nodeCount() != a.nodeCount();
  for (std::size_t i = 0; !differs && i < a.nodeCount(); ++i)
    differs = a.nodes()[i].descriptor != other_seed.nodes()[i].descriptor;
  EXPECT_TRUE(differs);
  EXPECT_THROW(trainVocabulary({}, options), std::invalid_argument);
  EXPECT_THROW(trainVocabulary(images, VocabularyTrainingOptions{1, 3, 1, 10}), std::invalid_argument);
}

// --- IncrementalVocabulary --------------------------------------------------------------------------------

TEST(IncrementalVocabulary, RepeatedDescriptorsShareAWordAndFarOnesCreateWords) {
  IncrementalVocabulary vocabulary(IncrementalVocabulary::Options{});
  std::mt19937 rng(9);
  const cv::Mat base = randomDescriptors(100, rng);
  const FeatureSet first = vocabulary.learn(featureSet(base));
  EXPECT_EQ(vocabulary.wordCount(), 100u);  // random descriptors are ~128 bits apart
  std::set<std::uint64_t> distinct;
  for (const WordId w : first.words)
    distinct.insert(w.value);
  EXPECT_EQ(distinct.size(), 100u);

  // The same points seen again with 0-31 bits of noise: the same words, nothing new (100 words fit in the
  // root leaf, so every query compares them all).
  cv::Mat again(0, kOrbDescriptorBytes, CV_8UC1);
  for (int r = 0; r < base.rows; ++r)
    again.push_back(flipped(base, r, static_cast<int>(rng() % 32), rng));
  const FeatureSet second = vocabulary.learn(featureSet(again));
  EXPECT_EQ(vocabulary.wordCount(), 100u);
  EXPECT_EQ(second.words, first.words);
  EXPECT_EQ(vocabulary.extract(featureSet(again)).words, first.words);

  // A far descriptor: extract() leaves it without a word, learn() makes it one.
  const cv::Mat far = randomDescriptors(1, rng);
  const FeatureSet unknown = vocabulary.extract(featureSet(far));
  EXPECT_FALSE(unknown.words[0].valid());
  EXPECT_EQ(vocabulary.wordCount(), 100u);
  const FeatureSet learnt = vocabulary.learn(featureSet(far));
  EXPECT_EQ(learnt.words[0], WordId(100));
  EXPECT_EQ(vocabulary.wordCount(), 101u);
  EXPECT_EQ(vocabulary.extract(featureSet(far)).words[0], WordId(100));
  EXPECT_TRUE(vocabulary.bagOfWords(unknown).empty());  // invalid words are ignored
}

TEST(IncrementalVocabulary, IdfFallsForWordsInEveryDocument) {
  IncrementalVocabulary vocabulary(IncrementalVocabulary::Options{});
  std::mt19937 rng(10);
  const cv::Mat common = randomDescriptors(20, rng);
  vocabulary.learn(featureSet(common));
  for (int doc = 1; doc < 6; ++doc) {
    cv::Mat d = common.clone();
    cv::Mat own = randomDescriptors(20, rng);
    d.push_back(own);
    const FeatureSet learnt = vocabulary.learn(featureSet(d));
    EXPECT_EQ(vocabulary.documentCount(), std::size_t(doc + 1));
    // Words of the common part are in every document: idf log(N / N) = 0; a word only this one has:
    // log(N / 1).
    EXPECT_NEAR(vocabulary.idf(learnt.words[0]), 0.0, 1e-12);
    EXPECT_NEAR(vocabulary.idf(learnt.words[20]), std::log(doc + 1.0), 1e-12);
  }
  // A bag mixing common words (idf 0) with words only one document has keeps only the latter, each with
  // weight 1/5 (same count, same idf).
  cv::Mat mixed = common.rowRange(0, 5).clone();
  const cv::Mat rare = randomDescriptors(5, rng);
  cv::Mat document7 = common.clone();
  document7.push_back(rare);
  const FeatureSet learnt7 = vocabulary.learn(featureSet(document7));
  const std::vector<WordId> rare_words(learnt7.words.begin() + 20, learnt7.words.end());
  mixed.push_back(rare);
  const BowVector bow = vocabulary.bagOfWords(vocabulary.extract(featureSet(mixed)));
  ASSERT_EQ(bow.size(), 5u);
  for (std::size_t i = 0; i < bow.size(); ++i) {
    EXPECT_EQ(bow[i].first, rare_words[i]);
    EXPECT_NEAR(bow[i].second, 0.2, 1e-6);
  }
  EXPECT_NEAR(vocabulary.idf(rare_words[0]), std::log(7.0), 1e-12);
}

// Clustered descriptors (as ORB's are: many views of few kinds of texture) grow a tree of several levels;
// the approximate search must return the brute-force nearest word for most queries near a word, and every
// learned descriptor must find its own word again.
TEST(IncrementalVocabulary, ApproximateSearchFindsTheNearestWordOnClusteredData) {
  IncrementalVocabulary vocabulary(IncrementalVocabulary::Options{});
  std::mt19937 rng(12);
  const cv::Mat centres = randomDescriptors(200, rng);
  cv::Mat descriptors(0, kOrbDescriptorBytes, CV_8UC1);
  for (int i = 0; i < 20000; ++i)
    descriptors.push_back(flipped(centres, static_cast<int>(rng() % 200), 40, rng));
  const FeatureSet learnt = vocabulary.learn(featureSet(descriptors));
  // The words' descriptors, by id: each word is created by the first descriptor that gets it.
  cv::Mat words(0, kOrbDescriptorBytes, CV_8UC1);
  for (int i = 0; i < descriptors.rows; ++i)
    if (learnt.words[i].value == static_cast<std::uint64_t>(words.rows)) words.push_back(descriptors.row(i));
  ASSERT_EQ(static_cast<std::size_t>(words.rows), vocabulary.wordCount());
  ASSERT_GT(words.rows, 50 * vocabulary.options().leaf_size);  // a tree, not a leaf

  // Every word's own descriptor follows that word's path: its word, exactly, and no new word.
  const FeatureSet again = vocabulary.extract(featureSet(words));
  for (int w = 0; w < words.rows; ++w)
    ASSERT_EQ(again.words[w].value, static_cast<std::uint64_t>(w));

  cv::Mat queries(0, kOrbDescriptorBytes, CV_8UC1);
  for (int q = 0; q < 2000; ++q)
    queries.push_back(
        flipped(words, static_cast<int>(rng() % words.rows), static_cast<int>(rng() % 41), rng));
  const FeatureSet found = vocabulary.extract(featureSet(queries));
  // Per band of the true nearest distance (0-20, 21-50 bits): queries, and those given the nearest word.
  std::array<int, 2> near{};
  std::array<int, 2> nearest{};
  for (int q = 0; q < queries.rows; ++q) {
    int best = 51;
    for (int w = 0; w < words.rows; ++w)
      best = std::min(best, hammingDistance(queries.ptr<std::uint8_t>(q), words.ptr<std::uint8_t>(w),
                                            kOrbDescriptorBytes));
    if (best > 50) continue;
    const int band = best <= 20 ? 0 : 1;
    ++near[band];
    nearest[band] += found.words[q].valid() &&
                     hammingDistance(queries.ptr<std::uint8_t>(q),
                                     words.ptr<std::uint8_t>(static_cast<int>(found.words[q].value)),
                                     kOrbDescriptorBytes) == best;
  }
  ASSERT_GT(near[0] + near[1], 1900);
  ASSERT_GT(near[0], 500);
  // Measured (defaults): 0-20 bits 83% (840 of 1017), 21-50 bits 63% (623 of 983).
  EXPECT_GE(nearest[0], 0.75 * near[0]) << nearest[0] << " of " << near[0];
  EXPECT_GE(nearest[1], 0.55 * near[1]) << nearest[1] << " of " << near[1];
}

// RTAB-Map's dictionary follows working memory: a set forgotten takes away the words no other set holds
// (extract no longer finds them, bags leave them out, the idf is over the sets left), and relearnt it
// brings them back under their ids, so the bags of the remaining sets are what they were.
TEST(IncrementalVocabulary, ForgettingASetRemovesItsOwnWordsAndRelearningBringsThemBack) {
  IncrementalVocabulary vocabulary(IncrementalVocabulary::Options{});
  std::mt19937 rng(21);
  const cv::Mat shared = randomDescriptors(30, rng);
  std::vector<FeatureSet> learnt;
  for (int doc = 0; doc < 3; ++doc) {
    cv::Mat d = shared.clone();
    d.push_back(randomDescriptors(40, rng));  // 40 words only this set has
    learnt.push_back(vocabulary.learn(featureSet(d)));
  }
  ASSERT_EQ(vocabulary.wordCount(), 30u + 3 * 40u);
  const BowVector bag_before = vocabulary.bagOfWords(learnt[0]);
  const auto version_before = vocabulary.version();

  vocabulary.forget(learnt[1]);
  EXPECT_EQ(vocabulary.wordCount(), 30u + 2 * 40u);
  EXPECT_EQ(vocabulary.documentCount(), 2u);
  // Its own words are gone: its descriptors find none of them; the shared ones are still found.
  const FeatureSet requantised = vocabulary.extract(featureSet(learnt[1].descriptors));
  for (int i = 0; i < 30; ++i)
    EXPECT_EQ(requantised.words[i], learnt[1].words[i]);
  for (int i = 30; i < 70; ++i)
    EXPECT_NE(requantised.words[i], learnt[1].words[i]) << "feature " << i;
  EXPECT_THROW(vocabulary.idf(learnt[1].words[40]), std::invalid_argument);
  EXPECT_NEAR(vocabulary.idf(learnt[0].words[40]), std::log(2.0), 1e-12);  // over the two sets left
  // A bag of the forgotten set keeps only the words still there.
  for (const auto& [word, weight] : vocabulary.bagOfWords(learnt[1]))
    EXPECT_TRUE(std::find(learnt[1].words.begin(), learnt[1].words.begin() + 30, word) !=
                learnt[1].words.begin() + 30);
  // A version taken before does not change.
  EXPECT_EQ(version_before->wordCount(), 30u + 3 * 40u);
  EXPECT_EQ(version_before->quantise(featureSet(learnt[1].descriptors)).words, learnt[1].words);
  // Forgetting it again is refused: its words are in no learnt set.
  EXPECT_THROW(vocabulary.forget(learnt[1]), std::invalid_argument);

  vocabulary.relearn(learnt[1]);
  EXPECT_EQ(vocabulary.wordCount(), 30u + 3 * 40u);
  EXPECT_EQ(vocabulary.documentCount(), 3u);
  EXPECT_EQ(vocabulary.extract(featureSet(learnt[1].descriptors)).words, learnt[1].words);
  EXPECT_EQ(vocabulary.bagOfWords(learnt[0]), bag_before);
  // A new word after all this gets a new id, never a forgotten one's.
  const FeatureSet fresh = vocabulary.learn(featureSet(randomDescriptors(1, rng)));
  EXPECT_EQ(fresh.words[0].value, 30u + 3 * 40u);

  for (const FeatureSet& set : learnt)
    vocabulary.forget(set);
  vocabulary.forget(fresh);
  EXPECT_EQ(vocabulary.wordCount(), 0u);
  EXPECT_EQ(vocabulary.documentCount(), 0u);
  EXPECT_FALSE(vocabulary.extract(featureSet(shared)).words[0].valid());
}

// Words forgotten from a tree of several levels leave their leaves (which may empty); the words left are
// still found exactly, and the forgotten ones come back on their own paths.
TEST(IncrementalVocabulary, ForgettingWorksAcrossASplitTree) {
  IncrementalVocabulary vocabulary(IncrementalVocabulary::Options{});
  std::mt19937 rng(22);
  std::vector<FeatureSet> learnt;
  for (int doc = 0; doc < 40; ++doc)
    learnt.push_back(vocabulary.learn(featureSet(randomDescriptors(100, rng))));
  ASSERT_EQ(vocabulary.wordCount(), 4000u);
  for (int doc = 0; doc < 40; doc += 2)
    vocabulary.forget(learnt[doc]);
  EXPECT_EQ(vocabulary.wordCount(), 2000u);
  for (int doc = 1; doc < 40; doc += 2)
    ASSERT_EQ(vocabulary.extract(featureSet(learnt[doc].descriptors)).words, learnt[doc].words) << doc;
  for (int doc = 0; doc < 40; doc += 2)
    vocabulary.relearn(learnt[doc]);
  EXPECT_EQ(vocabulary.wordCount(), 4000u);
  for (int doc = 0; doc < 40; ++doc)
    ASSERT_EQ(vocabulary.extract(featureSet(learnt[doc].descriptors)).words, learnt[doc].words) << doc;
}

// A map file keeps a version's contents(); restore() must give a vocabulary that quantises, weighs, learns
// and splits as the saved one goes on to (the loaded map continues exactly where it was left).
TEST(IncrementalVocabulary, RestoredContentsQuantiseAndLearnAsTheSavedVocabularyDoes) {
  IncrementalVocabulary saved(IncrementalVocabulary::Options{});
  std::mt19937 rng(31);
  std::vector<FeatureSet> learnt;
  for (int doc = 0; doc < 30; ++doc)  // 3000 words: the tree has split
    learnt.push_back(saved.learn(featureSet(randomDescriptors(100, rng))));
  saved.forget(learnt[3]);  // a forgotten set's words are not in the index
  const std::vector<std::uint8_t> contents = saved.version()->contents();

  IncrementalVocabulary restored(IncrementalVocabulary::Options{});
  restored.restore(contents);
  EXPECT_EQ(restored.wordCount(), saved.wordCount());
  EXPECT_EQ(restored.documentCount(), saved.documentCount());
  EXPECT_EQ(restored.version()->contents(), contents);
  for (int doc = 0; doc < 30; doc += 7) {
    const FeatureSet noisy = featureSet(flipped(learnt[doc].descriptors, 5, 20, rng));
    EXPECT_EQ(restored.extract(noisy).words, saved.extract(noisy).words) << doc;
    EXPECT_EQ(restored.bagOfWords(learnt[doc]), saved.bagOfWords(learnt[doc])) << doc;
  }
  for (int doc = 0; doc < 10; ++doc) {
    const FeatureSet next = featureSet(randomDescriptors(100, rng));
    EXPECT_EQ(restored.learn(next).words, saved.learn(next).words) << doc;
  }
  EXPECT_EQ(restored.version()->contents(), saved.version()->contents());
  restored.relearn(learnt[3]);
  saved.relearn(learnt[3]);
  EXPECT_EQ(restored.version()->contents(), saved.version()->contents());
}

TEST(IncrementalVocabulary, RestoreRefusesOtherContentsAndAVocabularyThatHasLearnt) {
  IncrementalVocabulary saved(IncrementalVocabulary::Options{});
  std::mt19937 rng(32);
  saved.learn(featureSet(randomDescriptors(50, rng)));
  const std::vector<std::uint8_t> contents = saved.version()->contents();

  IncrementalVocabulary other_distance(IncrementalVocabulary::Options{0.3, 16, 128, 256});
  EXPECT_THROW(other_distance.restore(contents), std::runtime_error);
  IncrementalVocabulary busy(IncrementalVocabulary::Options{});
  busy.learn(featureSet(randomDescriptors(10, rng)));
  EXPECT_THROW(busy.restore(contents), std::logic_error);
  IncrementalVocabulary fresh(IncrementalVocabulary::Options{});
  std::vector<std::uint8_t> truncated(contents.begin(), contents.end() - 7);
  EXPECT_THROW(fresh.restore(truncated), std::runtime_error);
  HierarchicalVocabulary trained = smallTrainedVocabulary();
  EXPECT_THROW(fresh.restore(trained.version()->contents()), std::runtime_error);
  EXPECT_EQ(fresh.wordCount(), 0u);  // nothing half restored
}

TEST(HierarchicalVocabulary, ContentsNameTheTreeAndRestoreRefusesAnotherOne) {
  HierarchicalVocabulary trained = smallTrainedVocabulary();
  EXPECT_NO_THROW(trained.restore(trained.version()->contents()));
  std::mt19937 rng(8);
  std::vector<cv::Mat> images;
  for (int i = 0; i < 20; ++i)
    images.push_back(randomDescriptors(100, rng));
  HierarchicalVocabulary other = trainVocabulary(images, VocabularyTrainingOptions{5, 3, 3, 10});
  try {
    other.restore(trained.version()->contents());
    ADD_FAILURE() << "another tree's contents were taken";
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find("checksum"), std::string::npos) << e.what();
  }
  IncrementalVocabulary incremental(IncrementalVocabulary::Options{});
  incremental.learn(featureSet(randomDescriptors(10, rng)));
  EXPECT_THROW(trained.restore(incremental.version()->contents()), std::runtime_error);
}

TEST(IncrementalVocabulary, RegistersAsIncrementalVocabularyWithoutAFile) {
  ComponentRegistry registry;
  IncrementalVocabulary::registerWith(registry);
  auto composition = Composition::parse(
      "loop_closing:\n  vocabulary: {component: incremental_vocabulary, params: {new_word_distance: "
      "0.25}}\n");
  const auto vocabulary = registry.create<VisualVocabulary>(composition.slot("loop_closing", "vocabulary"));
  auto* incremental = dynamic_cast<IncrementalVocabulary*>(vocabulary.get());
  ASSERT_NE(incremental, nullptr);
  EXPECT_EQ(incremental->options().new_word_distance, 0.25);
  EXPECT_EQ(incremental->options().branching, 16);
  EXPECT_EQ(incremental->options().leaf_size, 128);
  EXPECT_EQ(incremental->options().max_checks, 256);
  EXPECT_EQ(vocabulary->wordCount(), 0u);
  for (const std::string params :
       {"new_word_distance: 1.5", "new_word_distance: 0", "new_word_distance: 50", "new_word_distance: -0.1",
        "branching: 1", "branching: 65", "branching: 8, leaf_size: 7", "max_checks: 0"}) {
    auto bad = Composition::parse(
        "loop_closing:\n  vocabulary: {component: incremental_vocabulary, params: {" + params + "}}\n");
    EXPECT_THROW(registry.create<VisualVocabulary>(bad.slot("loop_closing", "vocabulary")), ConfigError)
        << params;
  }
  EXPECT_THROW(IncrementalVocabulary(IncrementalVocabulary::Options{0.195, 16, 128, 0}), ConfigError);
}

// --- any binary length ------------------------------------------------------------------------------------

const DescriptorKind kBinary512{"synthetic512", 512, DescriptorMetric::kHamming};
const DescriptorKind kBinary486{"synthetic486", 486, DescriptorMetric::kHamming};  // 61 bytes, 2 bits padding

// Random rows of `kind`, the padding bits of the last byte zero as extractors leave them.
cv::Mat randomRows(const DescriptorKind& kind, int rows, std::mt19937& rng) {
  cv::Mat d(rows, kind.bytes(), CV_8UC1);
  const int padding = 8 * kind.bytes() - kind.bits;
  for (int r = 0; r < rows; ++r) {
    for (int c = 0; c < kind.bytes(); ++c)
      d.at<std::uint8_t>(r, c) = static_cast<std::uint8_t>(rng() & 0xff);
    d.at<std::uint8_t>(r, kind.bytes() - 1) &= std::uint8_t(0xffu >> padding);
  }
  return d;
}

// A copy of row `row` with `flips` distinct bits (of the kind's `bits`) flipped.
cv::Mat flippedBits(const cv::Mat& d, int row, int flips, int bits, std::mt19937& rng) {
  cv::Mat out = d.row(row).clone();
  std::vector<int> order(bits);
  for (int i = 0; i < bits; ++i)
    order[i] = i;
  std::shuffle(order.begin(), order.end(), rng);
  for (int i = 0; i < flips; ++i)
    out.at<std::uint8_t>(0, order[i] / 8) ^= std::uint8_t(1u << (order[i] % 8));
  return out;
}

FeatureSet featureSetOf(const DescriptorKind& kind, const cv::Mat& descriptors) {
  FeatureSet f = featureSet(descriptors);
  f.descriptor_kind = kind;
  return f;
}

class AnyBinaryLength : public ::testing::TestWithParam<DescriptorKind> {};

TEST_P(AnyBinaryLength, IncrementalWordsBagsAndLearningScaleTheDistanceToTheLength) {
  const DescriptorKind kind = GetParam();
  IncrementalVocabulary vocabulary(IncrementalVocabulary::Options{});
  EXPECT_EQ(vocabulary.descriptorRefusal(kind), "");
  std::mt19937 rng(3);
  const cv::Mat base = randomRows(kind, 100, rng);
  const FeatureSet first = vocabulary.learn(featureSetOf(kind, base));
  EXPECT_EQ(vocabulary.wordCount(), 100u);  // random rows are about bits / 2 apart
  // new_word_distance 0.195 of the bits: 100 bits for 512, 95 for 486 (plus the inclusive bound's one bit).
  // Views within it find their word, views a little beyond it (far beyond ORB's 50 bits) make new words.
  const int within = distanceInBits(0.195, kind) + 1;
  cv::Mat near(0, kind.bytes(), CV_8UC1), beyond(0, kind.bytes(), CV_8UC1);
  for (int r = 0; r < base.rows; ++r) {
    near.push_back(flippedBits(base, r, within, kind.bits, rng));
    beyond.push_back(flippedBits(base, r, within + 1, kind.bits, rng));
  }
  EXPECT_EQ(vocabulary.extract(featureSetOf(kind, near)).words, first.words);
  for (const WordId w : vocabulary.extract(featureSetOf(kind, beyond)).words)
    EXPECT_FALSE(w.valid());
  const FeatureSet second = vocabulary.learn(featureSetOf(kind, near));
  EXPECT_EQ(second.words, first.words);
  EXPECT_EQ(vocabulary.documentCount(), 2u);

  // Enough words to split the root leaf several times: every learnt row finds its own word again.
  const cv::Mat many = randomRows(kind, 2000, rng);
  const FeatureSet learnt = vocabulary.learn(featureSetOf(kind, many));
  EXPECT_EQ(vocabulary.wordCount(), 2100u);
  EXPECT_EQ(vocabulary.extract(featureSetOf(kind, many)).words, learnt.words);
  // The bag: the first 100 words are in 2 of 3 documents (idf log 1.5), the new ones in 1 (log 3).
  const BowVector bow = vocabulary.bagOfWords(first);
  ASSERT_EQ(bow.size(), 100u);
  for (const auto& [word, weight] : bow)
    EXPECT_NEAR(weight, 0.01, 1e-6);
  EXPECT_NEAR(vocabulary.idf(first.words[0]), std::log(1.5), 1e-12);
  EXPECT_NEAR(vocabulary.idf(learnt.words[0]), std::log(3.0), 1e-12);
}

TEST_P(AnyBinaryLength, IncrementalRefusesAnotherKindOnceOneIsLearnt) {
  const DescriptorKind kind = GetParam();
  IncrementalVocabulary vocabulary(IncrementalVocabulary::Options{});
  std::mt19937 rng(4);
  vocabulary.learn(featureSetOf(kind, randomRows(kind, 10, rng)));
  EXPECT_THROW(vocabulary.extract(featureSet(randomDescriptors(5, rng))), std::invalid_argument);  // orb256
  EXPECT_THROW(vocabulary.learn(featureSet(randomDescriptors(5, rng))), std::invalid_argument);
  EXPECT_EQ(vocabulary.wordCount(), 10u);
  FeatureSet wrong_width = featureSetOf(kind, randomRows(kind, 5, rng).colRange(0, kind.bytes() - 1));
  EXPECT_THROW(vocabulary.extract(wrong_width), std::invalid_argument);
}

TEST_P(AnyBinaryLength, TrainedVocabularySavesLoadsAndRefusesAnotherLength) {
  const DescriptorKind kind = GetParam();
  std::mt19937 rng(8);
  std::vector<cv::Mat> images;
  for (int i = 0; i < 20; ++i)
    images.push_back(randomRows(kind, 100, rng));
  HierarchicalVocabulary trained = trainVocabulary(images, VocabularyTrainingOptions{5, 3, 3, 10});
  EXPECT_EQ(trained.descriptorBytes(), kind.bytes());
  EXPECT_GT(trained.wordCount(), 25u);
  for (std::size_t n = 1; n < trained.nodeCount(); ++n)
    ASSERT_EQ(trained.nodes()[n].descriptor.size(), std::size_t(kind.bytes()));

  const auto file = scratchFile("round_trip_" + kind.name + ".txt");
  trained.save(file);
  // One line per node: parent, leaf flag, the descriptor's bytes, weight.
  const std::string text = readText(file);
  const std::string second_line = text.substr(text.find('\n') + 1, text.find('\n', text.find('\n') + 1));
  std::istringstream fields(second_line.substr(0, second_line.find('\n')));
  std::string field;
  int count = 0;
  while (fields >> field)
    ++count;
  EXPECT_EQ(count, 3 + kind.bytes());

  HierarchicalVocabulary loaded(file);
  EXPECT_EQ(loaded.descriptorBytes(), kind.bytes());
  ASSERT_EQ(loaded.wordCount(), trained.wordCount());
  for (std::uint64_t w = 0; w < trained.wordCount(); ++w)
    ASSERT_EQ(loaded.wordWeight(WordId(w)), trained.wordWeight(WordId(w)));
  const FeatureSet features = featureSetOf(kind, randomRows(kind, 2000, rng));
  const FeatureSet a = trained.extract(features);
  const FeatureSet b = loaded.extract(features);
  EXPECT_EQ(a.words, b.words);
  EXPECT_EQ(trained.bagOfWords(a), loaded.bagOfWords(b));
  // A training image's rows reach the words of their clusters: not all one word.
  std::set<std::uint64_t> distinct;
  for (const WordId w : a.words)
    distinct.insert(w.value);
  EXPECT_GT(distinct.size(), 10u);

  // ORB (32 bytes) and the other test kind are another length: refused at start-up and per call.
  EXPECT_EQ(loaded.descriptorRefusal(kind), "");
  const std::string refusal = loaded.descriptorRefusal(kOrbDescriptorKind);
  EXPECT_NE(refusal.find(std::to_string(kind.bytes()) + "-byte"), std::string::npos) << refusal;
  EXPECT_NE(refusal.find("orb256"), std::string::npos) << refusal;
  EXPECT_NE(refusal.find(file.string()), std::string::npos) << refusal;
  EXPECT_THROW(loaded.extract(featureSet(randomDescriptors(5, rng))), std::invalid_argument);
  const DescriptorKind other = kind == kBinary512 ? kBinary486 : kBinary512;
  EXPECT_NE(loaded.descriptorRefusal(other), "");
}

INSTANTIATE_TEST_SUITE_P(Descriptors, AnyBinaryLength, ::testing::Values(kBinary512, kBinary486),
                         [](const auto& info) { return info.param.name; });

TEST(HierarchicalVocabulary, AnOrbVocabularyRefusesOtherLengthsAndTakesOrb) {
  const HierarchicalVocabulary orb = smallTrainedVocabulary();
  EXPECT_EQ(orb.descriptorBytes(), 32);
  EXPECT_EQ(orb.descriptorRefusal(kOrbDescriptorKind), "");
  EXPECT_NE(orb.descriptorRefusal(kBinary512), "");
  EXPECT_NE(orb.descriptorRefusal(kBinary486), "");
  EXPECT_NE(orb.descriptorRefusal(DescriptorKind{"none", 0, DescriptorMetric::kHamming}), "");
}

TEST(HierarchicalVocabulary, RejectsTextFilesMixingDescriptorLengths) {
  const HierarchicalVocabulary trained = smallTrainedVocabulary();
  const auto file = scratchFile("mixed_lengths.txt");
  trained.save(file);
  std::string text = readText(file);
  // Drop the last descriptor byte of the third node's line (line 4).
  std::size_t line = 0;
  for (int i = 0; i < 3; ++i)
    line = text.find('\n', line) + 1;
  const std::size_t end = text.find('\n', line);
  const std::size_t weight = text.rfind(' ', end - 1);
  const std::size_t last_byte = text.rfind(' ', weight - 1);
  text.erase(last_byte, weight - last_byte);
  writeText(file, text);
  const std::string error = loadError(file);
  EXPECT_NE(error.find("line 4"), std::string::npos) << error;
  EXPECT_NE(error.find("32 descriptor bytes"), std::string::npos) << error;
}

}  // namespace
}  // namespace modslam
