// Data parallelism (c10d/Gloo) with two real processes on loopback: the test re-launches its
// own binary as rank 0 and rank 1 (posix_spawn), each trains a few steps; afterwards both
// ranks hold bit-identical weights, the all-reduce averaged, and the result differs from a
// single-process run (so gradients really were exchanged).
#include "train/distributed.h"

#include <spawn.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cstdlib>
#include <filesystem>

#include <gtest/gtest.h>

#include "core/error.h"
#include "core/safetensors.h"
#include "model/weights.h"
#include "synthetic_episodes.h"
#include "train/checkpoint.h"
#include "train/trainer.h"

extern char** environ;

namespace muvla::train {
namespace {

namespace fs = std::filesystem;

model::ModelConfig TinyModel() {
  model::ModelConfig c;
  c.image_size = 16;
  c.patch_size = 8;
  c.vit_width = 16;
  c.vit_layers = 1;
  c.vit_heads = 2;
  c.vit_mlp = 16;
  c.width = 16;
  c.layers = 1;
  c.heads = 2;
  c.mlp_hidden = 32;
  c.vocab_size = 64;
  c.memory_tokens = 2;
  return c;
}

// Trains 3 steps and writes this rank's final weights to <out>/rank<r>.safetensors.
void TrainAndDump(std::unique_ptr<DataParallel> dp, const std::string& out, int rank) {
  auto pool = data::EpisodePool::FromEpisodes(DelayedCueEpisodes(8, 7));
  data::NormStats stats = pool->ComputeStats(false, "dp");
  model::Tokenizer tok = model::Tokenizer::Build({pool->episodes()[0].instruction}, 64);
  TrainConfig tc;
  tc.batch = 2;
  tc.tbptt_k = 2;
  tc.steps = 3;
  tc.log_every = 100;
  tc.out = out;
  Trainer t(TinyModel(), tc, pool, stats, tok, std::move(dp));
  t.Run();
  model::SaveModule(*t.model(), out + "/rank" + std::to_string(rank) + ".safetensors");
}

// The worker body; runs only when launched by the parent test below.
TEST(DataParallelWorker, Run) {
  const char* out = std::getenv("MUVLA_DP_OUT");
  if (out == nullptr) GTEST_SKIP() << "launched by DataParallel.TwoRanksAgree only";
  auto dp = DataParallel::FromEnvironment();
  ASSERT_NE(dp, nullptr);
  const int rank = dp->rank();
  // the all-reduce is a mean: ranks contribute 1 and 2
  torch::Tensor x = torch::full({3}, float(rank + 1));
  dp->AllReduceMean({x});
  EXPECT_TRUE(torch::allclose(x, torch::full({3}, 1.5f))) << x;
  // broadcast copies rank 0
  torch::Tensor y = torch::full({2}, float(rank * 10 + 3));
  dp->Broadcast({y});
  EXPECT_TRUE(torch::allclose(y, torch::full({2}, 3.0f))) << y;
  TrainAndDump(std::move(dp), out, rank);
}

int Spawn(const std::string& exe, const std::vector<std::string>& env_extra) {
  std::vector<std::string> env;
  for (char** e = environ; *e; ++e) env.emplace_back(*e);
  for (const auto& e : env_extra) env.push_back(e);
  std::vector<char*> envp, argv;
  for (auto& e : env) envp.push_back(e.data());
  envp.push_back(nullptr);
  std::string a0 = exe, a1 = "--gtest_filter=DataParallelWorker.Run";
  argv = {a0.data(), a1.data(), nullptr};
  pid_t pid = 0;
  EXPECT_EQ(posix_spawn(&pid, exe.c_str(), nullptr, nullptr, argv.data(), envp.data()), 0);
  return pid;
}

TEST(DataParallel, TwoRanksAgree) {
  if (std::getenv("MUVLA_DP_OUT") != nullptr) GTEST_SKIP() << "inside a worker";
  const std::string out = (fs::temp_directory_path() / ("muvla_dp_" + std::to_string(getpid()))).string();
  fs::remove_all(out);
  fs::create_directories(out);
  const std::string exe = fs::read_symlink("/proc/self/exe").string();
  const int port = 20000 + int(getpid() % 20000);
  std::vector<pid_t> pids;
  for (int r = 0; r < 2; ++r)
    pids.push_back(Spawn(exe, {"MUVLA_DP_OUT=" + out, "RANK=" + std::to_string(r), "WORLD_SIZE=2",
                               "MASTER_ADDR=127.0.0.1", "MASTER_PORT=" + std::to_string(port),
                               "OMP_NUM_THREADS=1"}));
  for (pid_t pid : pids) {
    int status = 0;
    ASSERT_EQ(waitpid(pid, &status, 0), pid);
    ASSERT_TRUE(WIFEXITED(status) && WEXITSTATUS(status) == 0) << "worker failed, status " << status;
  }
  auto w0 = core::ReadSafetensors(out + "/rank0.safetensors");
  auto w1 = core::ReadSafetensors(out + "/rank1.safetensors");
  ASSERT_EQ(w0.tensors.size(), w1.tensors.size());
  for (const auto& [name, t] : w0.tensors) EXPECT_EQ(t.bytes, w1.at(name).bytes) << name;
  // a single process on rank 0's data ends elsewhere: the ranks' gradients were averaged
  TrainAndDump(nullptr, out + "/single", 0);
  auto ws = core::ReadSafetensors(out + "/single/rank0.safetensors");
  bool any_differs = false;
  for (const auto& [name, t] : w0.tensors) any_differs = any_differs || t.bytes != ws.at(name).bytes;
  EXPECT_TRUE(any_differs);
  // rank 0 alone wrote the checkpoint, with both ranks' loader states
  const std::string ck = ResolveCheckpoint(out);
  EXPECT_TRUE(fs::exists(ck + "/loader_rank0.txt"));
  EXPECT_TRUE(fs::exists(ck + "/loader_rank1.txt"));
  fs::remove_all(out);
}

}  // namespace
}  // namespace muvla::train
