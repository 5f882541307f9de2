#include "core/observation.h"

#include <cmath>

#include "core/error.h"

namespace muvla::core {

const Image& Observation::camera(const std::string& name) const {
  std::string names;
  for (const auto& [n, img] : cameras) {
    if (n == name) return img;
    names += (names.empty() ? "" : ", ") + n;
  }
  MUVLA_FAIL("observation has no camera '{}' (cameras: {})", name, names);
}

bool ProjectToImage(const CameraPose& camera, const std::array<double, 3>& p, double* u,
                    double* v) {
  const double d[3] = {p[0] - camera.pos[0], p[1] - camera.pos[1], p[2] - camera.pos[2]};
  double c[3];  // d in the camera frame: the columns of xmat are the camera axes
  for (int j = 0; j < 3; ++j)
    c[j] = camera.xmat[j] * d[0] + camera.xmat[3 + j] * d[1] + camera.xmat[6 + j] * d[2];
  const double depth = -c[2];
  if (!(depth > 1e-9)) return false;
  constexpr double kPi = 3.14159265358979323846;
  const double f = 1.0 / std::tan(0.5 * camera.fovy_deg * kPi / 180.0);
  *u = f * c[0] / depth;
  *v = -f * c[1] / depth;  // image rows go down, the camera's y up
  return true;
}

}  // namespace muvla::core
