// Data parallelism over c10d (Gloo on CPU), launched with the usual torchrun variables:
// RANK, WORLD_SIZE, MASTER_ADDR (default 127.0.0.1), MASTER_PORT (default 29500).
// Recipe (formats-and-platform §8.5): broadcast every parameter from rank 0 at start-up; after
// each backward, all-reduce the gradients (flattened into one bucket) and divide by the world
// size; each rank draws its own loader streams (seed offset by rank); rank 0 alone writes
// checkpoints and metrics. M_init is an ordinary parameter here, so it is reduced with the rest.
#pragma once

#include <memory>
#include <string>
#include <vector>

#include <torch/torch.h>

namespace muvla::train {

class DataParallel {
 public:
  virtual ~DataParallel() = default;
  // nullptr when WORLD_SIZE is unset or 1; Error when the variables are malformed or the
  // build has no Gloo support.
  static std::unique_ptr<DataParallel> FromEnvironment();
  // Connects rank `rank` of `world` through a TCPStore at host:port.
  static std::unique_ptr<DataParallel> Connect(int rank, int world, const std::string& host, int port);

  virtual int rank() const = 0;
  virtual int world() const = 0;
  // Copies rank 0's values into every rank's tensors (in place).
  virtual void Broadcast(const std::vector<torch::Tensor>& tensors) = 0;
  // Replaces each tensor by the mean over ranks (one flattened bucket, in place).
  virtual void AllReduceMean(const std::vector<torch::Tensor>& tensors) = 0;
  virtual void Barrier() = 0;
};

}  // namespace muvla::train
