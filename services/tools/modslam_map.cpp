// modslam_map: what a map file holds (modslam_run --save-map, modslamd --save-map): its composition,
// camera, descriptors, keyframes, landmarks, loop edges and vocabulary. Exit status 0 when the file loads,
// 1 (with the reason) when this build would refuse it: the check a robot's start-up script can run.
#include <iostream>

#include <CLI/CLI.hpp>

#include "core/timing/stopwatch.hpp"
#include "services/maps/map_file.hpp"

using namespace modslam;

int main(int argc, char** argv) {
  CLI::App app{"Describe a modslam map file, or say why it cannot be loaded"};
  std::string file;
  app.add_option("file", file, "the map file")->required();
  CLI11_PARSE(app, argc, argv);
  try {
    Stopwatch watch;
    const SavedMap saved = loadMap(file);
    const double load_ms = watch.lapMs();
    std::size_t observations = 0;
    saved.map.points.forEach(
        [&](const std::shared_ptr<const MapPoint>& point) { observations += point->observations.size(); });
    std::printf("%s: map file format %d, %s composition, loaded in %.1f ms\n", file.c_str(),
                kMapFileFormatVersion, saved.composition.c_str(), load_ms);
    std::printf("camera: %dx%d, fx %.3f fy %.3f cx %.3f cy %.3f, baseline x fx %.3f\n", saved.camera.width,
                saved.camera.height, saved.camera.fx, saved.camera.fy, saved.camera.cx, saved.camera.cy,
                saved.camera.bf);
    std::printf("descriptors: %s\n",
                saved.descriptors ? describe(*saved.descriptors).c_str() : "none (empty map)");
    std::printf(
        "keyframes: %zu (%zu with a bag of words), landmarks: %zu (%zu observations), loop edges: %zu\n",
        saved.map.keyframes.size(), saved.keyframe_bags.size(), saved.map.points.size(), observations,
        saved.loop_edges.size());
    std::printf("maps: %zu (spanning trees joined by loop edges; more than one until a loop merges them)\n",
                mapCount(saved.map, saved.loop_edges));
    std::printf("vocabulary: %s (%zu bytes)\n",
                saved.vocabulary_component.empty() ? "none" : saved.vocabulary_component.c_str(),
                saved.vocabulary.size());
  } catch (const std::exception& e) {
    std::cerr << "modslam_map: " << e.what() << "\n";
    return 1;
  }
  return 0;
}
