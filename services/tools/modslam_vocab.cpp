// modslam_vocab: trains a DBoW2-style vocabulary of binary descriptors from images, or describes a
// vocabulary file.
//   modslam_vocab train --images <dir or files...> --out FILE [--config YAML] [--k 10] [--levels 6]
//                       [--seed 1]
//   modslam_vocab info FILE
// Training extracts features with whichever extractor the composition's features.extractor slot selects
// (the block both compositions read), with its parameters (without --config: orb_extractor with its
// defaults, which the shipped compositions use too: 1000 features, 8 levels, scale 1.2; the tool runs from
// any directory), so the vocabulary matches the descriptors the pipeline quantises, whatever their kind. It
// writes ORB-SLAM2's text format (ORBvoc.txt layout) with as many descriptor fields per node as the
// extractor's descriptors have bytes, which dbow2_vocabulary loads and checks against the extractor's kind at
// start-up.
#include <algorithm>
#include <cctype>
#include <chrono>
#include <cstdint>
#include <cstdio>
#include <exception>
#include <filesystem>
#include <optional>
#include <stdexcept>
#include <string>
#include <vector>

#include <CLI/CLI.hpp>
#include <opencv2/imgcodecs.hpp>

#include "components/component_catalogue.hpp"
#include "components/features/feature_inputs.hpp"
#include "components/place_recognition/hierarchical_vocabulary.hpp"
#include "components/place_recognition/vocabulary_training.hpp"
#include "core/composition/composition.hpp"
#include "core/entities/descriptor.hpp"

namespace {

bool isImage(const std::filesystem::path& path) {
  std::string extension = path.extension().string();
  std::transform(extension.begin(), extension.end(), extension.begin(),
                 [](unsigned char c) { return static_cast<char>(std::tolower(c)); });
  return extension == ".png" || extension == ".jpg" || extension == ".jpeg";
}

// Files as given; directories searched recursively for png/jpg, sorted per directory argument.
std::vector<std::filesystem::path> collectImages(const std::vector<std::string>& arguments) {
  std::vector<std::filesystem::path> images;
  for (const std::string& argument : arguments) {
    const std::filesystem::path path(argument);
    if (std::filesystem::is_directory(path)) {
      std::vector<std::filesystem::path> found;
      for (const auto& entry : std::filesystem::recursive_directory_iterator(path))
        if (entry.is_regular_file() && isImage(entry.path())) found.push_back(entry.path());
      std::sort(found.begin(), found.end());
      images.insert(images.end(), found.begin(), found.end());
    } else if (std::filesystem::is_regular_file(path)) {
      images.push_back(path);
    } else {
      throw std::runtime_error(argument + ": no such file or directory");
    }
  }
  return images;
}

double secondsSince(std::chrono::steady_clock::time_point start) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
}

int train(const std::vector<std::string>& image_arguments, const std::string& out, const std::string& config,
          const modslam::VocabularyTrainingOptions& options) {
  const auto start = std::chrono::steady_clock::now();
  const std::vector<std::filesystem::path> images = collectImages(image_arguments);
  if (images.empty()) throw std::runtime_error("no png/jpg images found");
  modslam::Composition composition =
      config.empty() ? modslam::Composition::parse("features: {extractor: {component: orb_extractor}}",
                                                   "the default extractor")
                     : modslam::Composition::load(config);
  const auto extractor = modslam::builtinComponents().create<modslam::FComponent<modslam::ImageFeatureInput>>(
      composition.slot("features", "extractor"));
  // The kind the extractor names, else (an extractor that names none) the kind of its first feature set;
  // every image's descriptors must be of it.
  std::optional<modslam::DescriptorKind> kind = extractor->producedDescriptors();
  std::vector<cv::Mat> descriptors;
  std::size_t total = 0;
  for (const auto& image : images) {
    const cv::Mat grey = cv::imread(image.string(), cv::IMREAD_GRAYSCALE);
    if (grey.empty()) throw std::runtime_error(image.string() + ": cannot be read as an image");
    const modslam::FeatureSet features = extractor->extract(modslam::ImageFeatureInput{grey, nullptr});
    if (!kind) kind = features.descriptor_kind;
    if (!kind->binary())
      throw std::runtime_error((config.empty() ? std::string("the default extractor") : config) +
                               ": features.extractor produces " + modslam::describe(*kind) +
                               "; a vocabulary is trained on binary descriptors");
    if (features.descriptor_kind != *kind)
      throw std::runtime_error(image.string() + ": the extractor produced " +
                               modslam::describe(features.descriptor_kind) + ", not " +
                               modslam::describe(*kind));
    descriptors.push_back(features.descriptors);
    total += descriptors.back().rows;
  }
  const double extraction_s = secondsSince(start);
  const modslam::HierarchicalVocabulary vocabulary = modslam::trainVocabulary(descriptors, options, out);
  vocabulary.save(out);
  std::printf(
      "modslam_vocab: %zu images, %zu %s descriptors (%.1f s), k %d L %d: %zu words, %zu nodes, trained "
      "in %.1f s -> %s\n",
      images.size(), total, modslam::describe(*kind).c_str(), extraction_s, options.k, options.levels,
      vocabulary.wordCount(), vocabulary.nodeCount(), secondsSince(start) - extraction_s, out.c_str());
  return 0;
}

int info(const std::string& file) {
  const auto start = std::chrono::steady_clock::now();
  try {
    const modslam::HierarchicalVocabulary vocabulary(file);
    std::printf("%s: loads (%.2f s)\n  k %d, L %d, %zu words, %zu nodes, %d-byte descriptors\n", file.c_str(),
                secondsSince(start), vocabulary.branching(), vocabulary.levels(), vocabulary.wordCount(),
                vocabulary.nodeCount(), vocabulary.descriptorBytes());
    return 0;
  } catch (const std::runtime_error& e) {
    std::printf("%s: does not load: %s\n", file.c_str(), e.what());
    return 1;
  }
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"Train or describe a DBoW2-style vocabulary of binary descriptors"};
  app.require_subcommand(1);

  CLI::App* train_command = app.add_subcommand("train", "Train a vocabulary from images (ORBvoc.txt format)");
  std::vector<std::string> images;
  std::string out;
  modslam::VocabularyTrainingOptions options;
  std::string config;  // empty: orb_extractor with its defaults
  train_command->add_option("--images", images, "Image files or directories (searched recursively)")
      ->required();
  train_command->add_option("--out", out, "Output vocabulary file (text format)")->required();
  train_command->add_option("--k", options.k, "Branching factor")->check(CLI::Range(2, 64));
  train_command->add_option("--levels", options.levels, "Depth of the tree")->check(CLI::Range(1, 10));
  train_command->add_option("--config", config,
                            "Composition whose features.extractor (component and parameters) extracts the "
                            "training descriptors (default: orb_extractor with its default parameters)");
  train_command->add_option("--seed", options.seed, "Seed of the k-means++ draws");

  CLI::App* info_command = app.add_subcommand("info", "Print k, L and the word count of a vocabulary file");
  std::string file;
  info_command->add_option("file", file, "Vocabulary (ORBvoc.txt text or DBoW2 .yml[.gz])")->required();
  CLI11_PARSE(app, argc, argv);

  try {
    if (*train_command) return train(images, out, config, options);
    return info(file);
  } catch (const std::exception& e) {
    std::fprintf(stderr, "modslam_vocab: %s\n", e.what());
    return 1;
  }
}
