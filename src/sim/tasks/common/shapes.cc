#include "sim/tasks/common/shapes.h"

#include <algorithm>
#include <cmath>

#include "core/error.h"

namespace muvla::sim {

namespace {

GeomSpec Box(double hx, double hy, double hz, double x = 0, double y = 0, double z = 0,
             double yaw = 0) {
  GeomSpec g;
  g.type = "box";
  g.size = {hx, hy, hz};
  g.pos = {x, y, z};
  g.quat = {std::cos(yaw / 2), 0, 0, std::sin(yaw / 2)};
  return g;
}

// Tube segments are capsules: analytic collisions (cylinders go through the slow general
// convex path) and a rounder ring; the spec's "cylinder segments" is a builder detail.
GeomSpec Segment(double r, double x1, double y1, double x2, double y2) {
  GeomSpec g;
  g.type = "capsule";
  g.size = {r, 0, 0};
  g.use_fromto = true;
  g.fromto = {x1, y1, 0, x2, y2, 0};
  return g;
}

// `segments` straight cylinders along an arc of `radius` about (cx, 0) from angle a0 to a1.
void Arc(std::vector<GeomSpec>* out, double cx, double radius, double tube, int segments,
         double a0, double a1) {
  for (int i = 0; i < segments; ++i) {
    const double t0 = a0 + (a1 - a0) * i / segments;
    const double t1 = a0 + (a1 - a0) * (i + 1) / segments;
    out->push_back(Segment(tube, cx + radius * std::cos(t0), radius * std::sin(t0),
                           cx + radius * std::cos(t1), radius * std::sin(t1)));
  }
}

}  // namespace

std::vector<GeomSpec> RingTarget(double radius, const std::array<double, 3>& a,
                                 const std::array<double, 3>& b, int group) {
  std::vector<GeomSpec> rings;
  for (int i = 0; i < 5; ++i) {
    GeomSpec g;
    g.type = "cylinder";
    g.size = {radius * (5 - i) / 5.0, 0.0001, 0};
    g.pos = {0, 0, 0.0001 + 0.0002 * i};
    g.rgb = i % 2 == 0 ? a : b;
    g.group = group;
    g.visual_only = true;
    rings.push_back(g);
  }
  return rings;
}

const char* ShapeName(Shape shape) {
  static const char* kNames[kNumShapes] = {"cube",  "sphere",   "cylinder", "cross",   "torus",
                                           "star",  "pyramide", "t_shape",  "crescent"};
  return kNames[int(shape)];
}

std::vector<GeomSpec> ShapeGeoms(Shape shape) {
  constexpr double s = 0.02;
  std::vector<GeomSpec> g;
  switch (shape) {
    case Shape::kCube:
      g.push_back(Box(s, s, s));
      break;
    case Shape::kSphere: {
      GeomSpec sphere;
      sphere.type = "sphere";
      sphere.size = {s, 0, 0};
      g.push_back(sphere);
      break;
    }
    case Shape::kCylinder: {  // MuJoCo cylinders are z-aligned: upright as specified
      GeomSpec cyl;
      cyl.type = "cylinder";
      cyl.size = {s, s, 0};
      g.push_back(cyl);
      break;
    }
    case Shape::kCross:
      g.push_back(Box(0.03, 0.0075, 0.0075));
      g.push_back(Box(0.0075, 0.03, 0.0075));
      break;
    case Shape::kTorus:  // ring radius 0.02, tube 0.01, 8 cylinder segments
      Arc(&g, 0, 0.02, 0.01, 8, 0, 2 * M_PI);
      break;
    case Shape::kStar:  // 5 boxes radiating at 72° steps, centred 0.015 out
      for (int k = 0; k < 5; ++k) {
        const double a = 2 * M_PI * k / 5;
        g.push_back(Box(0.015, 0.0075, 0.0075, 0.015 * std::cos(a), 0.015 * std::sin(a), 0, a));
      }
      break;
    case Shape::kPyramide:
      g.push_back(Box(0.02, 0.02, 0.005, 0, 0, 0));
      g.push_back(Box(0.014, 0.014, 0.005, 0, 0, 0.01));
      g.push_back(Box(0.008, 0.008, 0.005, 0, 0, 0.02));
      break;
    case Shape::kTShape:
      g.push_back(Box(0.02, 0.0075, 0.0075, 0, 0.0325, 0));
      g.push_back(Box(0.0075, 0.0075, 0.02, 0, 0.02, 0));
      break;
    case Shape::kCrescent:  // two 12-segment half rings, inner one shifted +0.007 in x
      Arc(&g, 0, 0.02, 0.01, 12, -M_PI / 2, M_PI / 2);
      Arc(&g, 0.007, 0.01, 0.01, 12, -M_PI / 2, M_PI / 2);
      break;
  }
  MUVLA_CHECK(!g.empty(), "ShapeGeoms: unknown shape {}", int(shape));
  return g;
}

double ShapeLowestZ(Shape shape) {
  double low = 0;
  for (const GeomSpec& g : ShapeGeoms(shape)) {
    if (g.use_fromto) {
      low = std::min(low, std::min(g.fromto[2], g.fromto[5]) - g.size[0]);
    } else if (g.type == "sphere") {
      low = std::min(low, g.pos[2] - g.size[0]);
    } else if (g.type == "cylinder" || g.type == "capsule") {
      low = std::min(low, g.pos[2] - g.size[1]);
    } else {  // boxes are only yawed
      low = std::min(low, g.pos[2] - g.size[2]);
    }
  }
  return low;
}

const std::vector<Colour>& RememberColorPalette() {
  static const std::vector<Colour> kPalette = {
      {"Red", {255, 0, 0}},       {"Lime", {0, 255, 0}},    {"Blue", {0, 0, 255}},
      {"Yellow", {255, 255, 0}},  {"Magenta", {255, 0, 255}}, {"Cyan", {0, 255, 255}},
      {"Maroon", {128, 0, 0}},    {"Olive", {255, 128, 0}}, {"Teal", {0, 128, 128}}};
  return kPalette;
}

const std::vector<Colour>& OodPalette() {
  static const std::vector<Colour> kPalette = {{"Pink", {255, 192, 203}},
                                               {"Orange", {255, 165, 0}},
                                               {"Purple", {128, 0, 128}},
                                               {"Brown", {139, 69, 19}},
                                               {"White", {255, 255, 255}}};
  return kPalette;
}

const std::vector<Colour>& ShapeAndColorPalette() {
  static const std::vector<Colour> kPalette = {
      {"Red", {255, 0, 0}}, {"Green", {0, 255, 0}}, {"Blue", {0, 0, 255}}};
  return kPalette;
}

}  // namespace muvla::sim
