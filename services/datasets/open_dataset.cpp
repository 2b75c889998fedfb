// openDataset: recognises a sequence's layout from the files it holds and opens the matching reader.
#include <system_error>

#include "services/datasets/dataset.hpp"
#include "services/datasets/euroc_dataset.hpp"
#include "services/datasets/kitti_dataset.hpp"
#include "services/datasets/tum_dataset.hpp"

namespace modslam {

std::unique_ptr<Dataset> openDataset(const std::filesystem::path& directory,
                                     const std::filesystem::path& calibration_override) {
  namespace fs = std::filesystem;
  std::error_code error;
  if (!fs::is_directory(directory, error))
    throw DatasetError(directory.string() + ": dataset directory not found");
  if (fs::is_directory(directory / "mav0", error))
    return std::make_unique<EurocDataset>(directory, calibration_override);
  if (fs::is_regular_file(directory / "times.txt", error) && fs::is_directory(directory / "image_0", error))
    return std::make_unique<KittiDataset>(directory, calibration_override);
  if (fs::is_regular_file(directory / "rgb.txt", error) ||
      fs::is_regular_file(directory / "associations.txt", error))
    return std::make_unique<TumDataset>(directory, calibration_override);
  throw DatasetError(
      directory.string() +
      ": not a recognised dataset layout; looked for mav0/ (EuRoC MAV), times.txt with image_0/ "
      "(KITTI odometry), and rgb.txt or associations.txt (TUM RGB-D, synthetic, 7-Scenes)");
}

}  // namespace modslam
