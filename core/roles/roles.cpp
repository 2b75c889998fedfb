#include "core/roles/roles.hpp"

namespace modslam {

std::string_view roleName(Role role) {
  switch (role) {
    case Role::kX:
      return "X (pose)";
    case Role::kF:
      return "F (features)";
    case Role::kC:
      return "C (correspondences)";
    case Role::kOE:
      return "OE (trajectory/map estimate)";
    case Role::kDM:
      return "DM (data-set management)";
    case Role::kDS:
      return "DS (storage)";
  }
  return "unknown role";
}

}  // namespace modslam
