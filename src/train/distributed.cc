#include "train/distributed.h"

#include <cstdlib>

#include "core/error.h"

#ifdef USE_C10D_GLOO
#include <torch/csrc/distributed/c10d/PrefixStore.hpp>
#include <torch/csrc/distributed/c10d/ProcessGroupGloo.hpp>
#include <torch/csrc/distributed/c10d/TCPStore.hpp>
#endif

namespace muvla::train {

namespace {

int EnvInt(const char* name, int fallback) {
  const char* v = std::getenv(name);
  if (v == nullptr || *v == '\0') return fallback;
  char* end = nullptr;
  const long x = std::strtol(v, &end, 10);
  MUVLA_CHECK(end != v && *end == '\0', "environment variable {}='{}' is not an integer", name, v);
  return int(x);
}

#ifdef USE_C10D_GLOO
class GlooDataParallel final : public DataParallel {
 public:
  GlooDataParallel(int rank, int world, const std::string& host, int port) : rank_(rank), world_(world) {
    c10d::TCPStoreOptions so;
    so.port = uint16_t(port);
    so.isServer = rank == 0;
    so.numWorkers = world;
    so.waitWorkers = true;
    so.timeout = std::chrono::seconds(120);
    auto store = c10::make_intrusive<c10d::TCPStore>(host, so);
    auto opts = c10d::ProcessGroupGloo::Options::create(std::chrono::seconds(300));
    opts->devices.push_back(c10d::ProcessGroupGloo::createDeviceForHostname(host));
    group_ = c10::make_intrusive<c10d::ProcessGroupGloo>(
        c10::make_intrusive<c10d::PrefixStore>("muvla", store), rank, world, opts);
  }
  int rank() const override { return rank_; }
  int world() const override { return world_; }

  void Broadcast(const std::vector<torch::Tensor>& tensors) override {
    torch::NoGradGuard g;
    torch::Tensor flat = Flatten(tensors);
    std::vector<torch::Tensor> buf{flat};
    group_->broadcast(buf)->wait();
    Unflatten(flat, tensors);
  }

  void AllReduceMean(const std::vector<torch::Tensor>& tensors) override {
    torch::NoGradGuard g;
    torch::Tensor flat = Flatten(tensors);
    std::vector<torch::Tensor> buf{flat};
    group_->allreduce(buf)->wait();
    flat.div_(world_);
    Unflatten(flat, tensors);
  }

  void Barrier() override { group_->barrier()->wait(); }

 private:
  static torch::Tensor Flatten(const std::vector<torch::Tensor>& ts) {
    std::vector<torch::Tensor> parts;
    for (const auto& t : ts) parts.push_back(t.detach().reshape({-1}).to(torch::kFloat32));
    return torch::cat(parts).contiguous();
  }
  static void Unflatten(const torch::Tensor& flat, const std::vector<torch::Tensor>& ts) {
    int64_t off = 0;
    for (const auto& t : ts) {
      const int64_t n = t.numel();
      t.detach().copy_(flat.slice(0, off, off + n).view(t.sizes()).to(t.scalar_type()));
      off += n;
    }
  }
  int rank_, world_;
  c10::intrusive_ptr<c10d::ProcessGroupGloo> group_;
};
#endif

}  // namespace

std::unique_ptr<DataParallel> DataParallel::Connect(int rank, int world, const std::string& host,
                                                    int port) {
  MUVLA_CHECK(world >= 1 && rank >= 0 && rank < world,
              "data parallel: RANK={} must be in [0, WORLD_SIZE={})", rank, world);
#ifdef USE_C10D_GLOO
  return std::make_unique<GlooDataParallel>(rank, world, host, port);
#else
  MUVLA_FAIL("data parallel: this build has no Gloo support (rebuild with libgloo-dev installed)");
#endif
}

std::unique_ptr<DataParallel> DataParallel::FromEnvironment() {
  const int world = EnvInt("WORLD_SIZE", 1);
  if (world <= 1) return nullptr;
  const int rank = EnvInt("RANK", -1);
  MUVLA_CHECK(rank >= 0, "data parallel: WORLD_SIZE={} is set but RANK is not", world);
  const char* host = std::getenv("MASTER_ADDR");
  return Connect(rank, world, host && *host ? host : "127.0.0.1", EnvInt("MASTER_PORT", 29500));
}

}  // namespace muvla::train
