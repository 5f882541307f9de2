// `muvla diagnose` end to end on tiny checkpoints (m = 2 and m = 0) and the procedural
// DelayedCue task: every diagnostic writes its files and its report section, the report passes
// the headless-Chromium check, a rerun resumes from the files, and another question in the same
// directory is refused.
#include <chrono>
#include <cstdlib>
#include <filesystem>

#include <gtest/gtest.h>
#include <torch/torch.h>

#include "../common/temp_dir.h"
#include "../common/tiny_checkpoint.h"
#include "core/error.h"
#include "core/files.h"
#include "core/json_file.h"
#include "diag/diagnose.h"

namespace muvla::diag {
namespace {

TEST(DiagnoseTest, EveryDiagnosticReportsAndResumes) {
  torch::manual_seed(0);
  const std::string root = testing::ScratchDir("diagnose");
  TinyCheckpoint(root + "/k2", 2);
  TinyCheckpoint(root + "/m0", 0);
  DiagnoseConfig c;
  c.checkpoints = {root + "/k2", root + "/m0"};
  c.tasks = {"DelayedCue3-v0"};
  c.episodes = 6;
  c.phase_episodes = 4;
  c.probe_episodes = 45;
  c.chunks = {1, 2};
  c.phase_lengths = {2, 6};
  c.num_envs = 3;
  c.env_threads = 1;
  c.out = root + "/diag";
  c.command = "muvla diagnose (test)";
  const nlohmann::json first = RunDiagnose(c);
  for (const Diagnostic& d : Diagnostics()) EXPECT_TRUE(first.contains(d.name)) << d.name;
  EXPECT_TRUE(core::FileExists(c.out + "/report.html"));
  EXPECT_TRUE(core::FileExists(c.out + "/summary.json"));
  // the interventions ran for m = 2 only; every condition has its file
  const nlohmann::json& iv = first["interventions"];
  ASSERT_EQ(iv.size(), 2u);
  for (auto it = iv.begin(); it != iv.end(); ++it) {
    const bool mem = it.value()["memory_tokens"].get<int>() > 0;
    for (const char* k : {"noise", "freeze_first", "zero", "swap"}) {
      EXPECT_EQ(it.value().contains(k), mem) << it.key() << " " << k;
      EXPECT_EQ(core::FileExists(c.out + "/interventions/" + it.key() + "_" + k + ".json"), mem);
    }
    EXPECT_EQ(it.value()["none"]["episodes"].get<int>(), 6);
  }
  // the colour swap applies to RememberColor only: nothing here
  EXPECT_TRUE(first["colour_swap"].empty());
  EXPECT_EQ(first["phase_sweep"].size(), 2u);
  // videos: 5 interventions for m = 2, 1 for m = 0
  int videos = 0;
  for (const auto& e : first["videos"]) {
    for (const auto& v : e["videos"]) {
      EXPECT_TRUE(core::FileExists(c.out + "/" + v["file"].get<std::string>())) << v;
      ++videos;
    }
  }
  EXPECT_EQ(videos, 6);

  // the report in headless Chromium: no broken image or video, no console error, no empty figure
  {
    const std::string cmd = "/usr/bin/python3 " MUVLA_SOURCE_DIR "/test/diag/check_report.py " +
                            c.out + "/report.html --screenshot " + root + "/shot.png";
    EXPECT_EQ(std::system(cmd.c_str()), 0) << cmd;
  }

  // a rerun reads every condition back: the same numbers, and no episode run again
  const auto start = std::chrono::steady_clock::now();
  const nlohmann::json second = RunDiagnose(c);
  const double s = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  for (const char* k : {"interventions", "chunk_sweep", "phase_sweep", "linear_probe"})
    EXPECT_EQ(first[k], second[k]) << k;
  EXPECT_LT(s, 20.0) << "the resumed run should only rebuild the report";

  // another question in the same directory is refused, naming the difference
  DiagnoseConfig other = c;
  other.episodes = 8;
  try {
    RunDiagnose(other);
    FAIL() << "a different episode count in the same --out was accepted";
  } catch (const core::Error& e) {
    EXPECT_NE(std::string(e.what()).find("episodes"), std::string::npos) << e.what();
  }
  DiagnoseConfig bad = c;
  bad.only = {"nonsense"};
  EXPECT_THROW(RunDiagnose(bad), core::Error);
}

}  // namespace
}  // namespace muvla::diag
