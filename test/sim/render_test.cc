// Rendering tests: images are upright (table at the bottom of the base view, spec §1.4 flip),
// deterministic, the cue object is visible during the cue phase, absent in the empty phase,
// and all candidates are visible after the reveal; the ShellGame ball never shows in either
// camera once the mugs cover it, also while the expert pushes a mug (wrist camera housing).
// A task rendering through a reused GL context (another task's, of another family) gives the
// same pixels as one with a fresh context.
#include <algorithm>
#include <array>
#include <cmath>
#include <cstdio>
#include <cstdlib>

#include "sim/gl_context.h"
#include "sim/tasks/common/shapes.h"
#include "sim_fixture.h"

namespace muvla::sim {
namespace {

using testing::StrictMujocoTest;

// Pixels whose colour is close to `rgb` in the image (object faces are shaded, so the test
// accepts the hue at any brightness above a floor: the channel pattern must match).
int CountColour(const core::Image& img, const std::array<int, 3>& rgb) {
  int count = 0;
  for (int y = 0; y < img.height; ++y) {
    for (int x = 0; x < img.width; ++x) {
      const uint8_t* p = img.at(y, x);
      bool match = true;
      for (int c = 0; c < 3; ++c) {
        if (rgb[c] == 255 && p[c] < 90) match = false;
        if (rgb[c] == 0 && p[c] > 40) match = false;
      }
      const int hi = std::max({int(p[0]), int(p[1]), int(p[2])});
      if (match && hi >= 90) ++count;
    }
  }
  return count;
}

class RenderTest : public StrictMujocoTest {};

TEST_F(RenderTest, CueVisibleDuringCueAbsentAfterAndCandidatesRevealed) {
  auto task = MakeTask("RememberColor3-VLA-v0");  // Red, Lime, Blue: pure channel colours
  const auto& palette = RememberColorPalette();
  for (uint64_t seed : {21u, 22u, 23u}) {
    core::Observation obs = task->Reset(seed);
    const int target = int(task->episode_info().at("target"));
    const int cue = int(task->episode_info().at("cue_steps"));
    const int empty = int(task->episode_info().at("empty_steps"));
    std::vector<core::Observation> frames{obs};
    while (!task->done()) frames.push_back(task->Step({}).observation);
    for (int t = 0; t < int(frames.size()); ++t) {
      const core::Image& base = frames[t].camera("base");
      for (int k = 0; k < 3; ++k) {
        const int n = CountColour(base, palette[k].rgb);
        const bool visible = t < cue ? k == target : t >= cue + empty;
        if (visible) {
          EXPECT_GE(n, 6) << palette[k].name << " should be visible at t=" << t;
        } else {
          EXPECT_EQ(n, 0) << palette[k].name << " should be hidden at t=" << t;
        }
      }
    }
  }
}

// Observation::camera_poses against the pixels: each candidate's recorded place, projected with
// core::ProjectToImage through the pose of the step, lands on the centroid of that candidate's
// colour in both cameras, at the reveal and while the expert moves the arm (and the wrist
// camera with it). Tolerance 0.05 in the [-1, 1] frame (3.2 px at 128): the visible faces'
// centroid is not the cube's centre under perspective. The expert hovers 0.04 m above the
// target here: at the default 0.02 the wrist camera looks down on the cube from so close that
// the fingers cut its visible faces (centroid off by up to 0.055), which is not the pose's error.
TEST_F(RenderTest, CameraPosesProjectObjectsOntoTheirPixels) {
  // Red, Lime, Blue: pure channel colours
  auto task = MakeTask("RememberColor3-VLA-v0", {{"expert_hover", 0.04}});
  const auto& palette = RememberColorPalette();
  double worst = 0;
  int checked = 0;
  for (uint64_t seed : {41u, 42u}) {
    core::Observation obs = task->Reset(seed);
    const auto info = task->episode_info();
    const int reveal = int(info.at("goal_from"));
    while (!task->done()) {
      if (obs.step >= reveal && obs.step % 4 == 0) {
        ASSERT_EQ(obs.camera_poses.size(), obs.cameras.size());
        for (size_t c = 0; c < obs.cameras.size(); ++c) {
          const core::Image& img = obs.cameras[c].second;
          for (int k = 0; k < 3; ++k) {
            const std::string p = "object" + std::to_string(k) + "_";
            double u = 0, v = 0;
            if (!core::ProjectToImage(obs.camera_poses[c],
                                      {info.at(p + "x"), info.at(p + "y"), info.at(p + "z")}, &u, &v))
              continue;
            double sx = 0, sy = 0;
            int n = 0;
            for (int y = 0; y < img.height; ++y)
              for (int x = 0; x < img.width; ++x) {
                core::Image one(1, 1);
                std::copy(img.at(y, x), img.at(y, x) + 3, one.pixels.begin());
                if (CountColour(one, palette[k].rgb) == 0) continue;
                sx += (x + 0.5) / img.width * 2 - 1;
                sy += (y + 0.5) / img.height * 2 - 1;
                ++n;
              }
            // a cube cut by the frame edge or hidden behind the fingers has a biased centroid
            if (n < 12 || std::abs(u) > 0.75 || std::abs(v) > 0.75) continue;
            const double err = std::max(std::abs(sx / n - u), std::abs(sy / n - v));
            worst = std::max(worst, err);
            ++checked;
            EXPECT_LT(err, 0.05) << palette[k].name << " in camera " << obs.cameras[c].first
                                 << " at t=" << obs.step << ": projected (" << u << ", " << v
                                 << "), pixels (" << sx / n << ", " << sy / n << ")";
          }
        }
      }
      obs = task->Step(task->ExpertAction()).observation;
    }
  }
  EXPECT_GE(checked, 20);
  std::printf("camera pose projection: %d checks, worst error %.4f\n", checked, worst);
}

TEST_F(RenderTest, ImagesAreUprightAndDeterministic) {
  auto a = MakeTask("RememberShape5-VLA-v0");
  auto b = MakeTask("RememberShape5-VLA-v0");
  const core::Observation oa = a->Reset(31), ob = b->Reset(31);
  EXPECT_TRUE(oa.camera("base") == ob.camera("base"));
  EXPECT_TRUE(oa.camera("wrist") == ob.camera("wrist"));
  // Base camera: the bottom rows look straight down at the table (wood: R > B), the top rows
  // look far past the robot at the darker ground/background.
  const core::Image& base = oa.camera("base");
  auto row_mean = [&](int y, int c) {
    double s = 0;
    for (int x = 0; x < base.width; ++x) s += base.at(y, x)[c];
    return s / base.width;
  };
  EXPECT_GT(row_mean(base.height - 1, 0) - row_mean(base.height - 1, 2), 30);
  EXPECT_GT(row_mean(base.height - 1, 0), row_mean(0, 0) + 20);
  // the wrist camera looks down at the table too: wood colour dominates its lower half
  const core::Image& wrist = oa.camera("wrist");
  double r = 0, bl = 0;
  for (int y = wrist.height / 2; y < wrist.height; ++y)
    for (int x = 0; x < wrist.width; ++x) {
      r += wrist.at(y, x)[0];
      bl += wrist.at(y, x)[2];
    }
  EXPECT_GT(r, bl);
}

TEST_F(RenderTest, ReusedContextsRenderLikeFreshOnes) {
  // take every pooled context, so the next task gets a fresh one
  std::vector<std::unique_ptr<Task>> holders;
  while (GlContext::PooledContexts() > 0) holders.push_back(MakeTask("RememberColor3-VLA-v0"));
  auto fresh = MakeTask("RememberShape5-VLA-v0");
  // another family's task renders a few frames, then leaves its context as the only pooled one
  {
    auto other = MakeTask("ShellGamePush-VLA-v0");
    other->Reset(5);
    for (int t = 0; t < 3; ++t) other->Step(other->ExpertAction());
  }
  ASSERT_EQ(GlContext::PooledContexts(), 1u);
  auto reused = MakeTask("RememberShape5-VLA-v0");
  ASSERT_EQ(GlContext::PooledContexts(), 0u);
  core::Observation a = fresh->Reset(31), b = reused->Reset(31);
  for (int t = 0; t < 8; ++t) {
    for (const char* cam : {"base", "wrist"}) {
      const core::Image &ia = a.camera(cam), &ib = b.camera(cam);
      ASSERT_EQ(ia.pixels.size(), ib.pixels.size());
      int differ = 0;
      for (size_t i = 0; i < ia.pixels.size(); ++i) differ += ia.pixels[i] != ib.pixels[i];
      EXPECT_EQ(differ, 0) << cam << " camera, step " << t << ": " << differ << " bytes differ";
    }
    const core::Action act = fresh->ExpertAction();
    a = fresh->Step(act).observation;
    b = reused->Step(act).observation;
  }
}

// Regression (wrist-view leak): while the ShellGamePush expert pushed the ball's cup, the
// wrist camera came within its 1 cm near plane of the mug's closed end (or, pushing lower,
// inside the mug) and saw the red ball. The camera housing collides now and the expert pushes
// with the camera above the mug: after the cue phase no red pixel may appear in any camera.
TEST_F(RenderTest, ShellGameBallHiddenFromBothCamerasAfterTheCue) {
  for (const char* name : {"ShellGamePush-VLA-v0", "ShellGameTouch-VLA-v0"}) {
    auto task = MakeTask(name);
    for (uint64_t seed : {4242424242ull, 4242424243ull, 4242424244ull, 4242424245ull}) {
      core::Observation obs = task->Reset(seed);
      const int cue = int(task->episode_info().at("cue_steps"));
      while (true) {
        if (obs.step >= cue) {
          for (const char* cam : {"base", "wrist"}) {
            EXPECT_EQ(CountColour(obs.camera(cam), {255, 0, 0}), 0)
                << name << " seed " << seed << ": the ball shows in the " << cam
                << " camera at t=" << obs.step;
          }
        }
        if (task->done()) break;
        obs = task->Step(task->ExpertAction()).observation;
      }
    }
  }
}

}  // namespace
}  // namespace muvla::sim
