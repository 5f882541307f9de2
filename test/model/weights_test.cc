// Tests for model/weights: loading rejects non-finite weights, naming the tensor and the file
// (such a checkpoint once loaded, and evaluation died later on "action[0] is not finite").
#include "model/weights.h"

#include <cmath>
#include <limits>

#include <gtest/gtest.h>
#include <torch/torch.h>

#include "core/error.h"
#include "core/safetensors.h"

namespace muvla::model {
namespace {

struct Tiny : torch::nn::Module {
  Tiny() {
    a = register_module("a", torch::nn::Linear(3, 2));
    b = register_module("b", torch::nn::Linear(2, 2));
  }
  torch::nn::Linear a{nullptr}, b{nullptr};
};

TEST(LoadModule, RefusesNonFiniteWeightsNamingTheTensorAndTheFile) {
  torch::manual_seed(3);
  Tiny saved;
  const std::string path = ::testing::TempDir() + "/weights_nonfinite.safetensors";
  SaveModule(saved, path);
  {
    Tiny loaded;  // the finite file loads, equal
    LoadModule(loaded, path);
    EXPECT_TRUE(torch::equal(loaded.b->weight, saved.b->weight));
  }
  for (const float bad : {std::numeric_limits<float>::quiet_NaN(),
                          std::numeric_limits<float>::infinity(),
                          -std::numeric_limits<float>::infinity()}) {
    core::SafetensorsFile file = core::ReadSafetensors(path);
    file.tensors.at("b.weight").as<float>()[3] = bad;  // flat index 3 of (2, 2)
    const std::string bad_path = ::testing::TempDir() + "/weights_nonfinite_bad.safetensors";
    core::WriteSafetensors(bad_path, file);
    Tiny loaded;
    const torch::Tensor before = loaded.b->weight.clone();
    try {
      LoadModule(loaded, bad_path);
      ADD_FAILURE() << "a weight of " << bad << " was loaded";
    } catch (const core::Error& e) {
      const std::string what = e.what();
      EXPECT_NE(what.find(bad_path + ": tensor 'b.weight' holds 1 non-finite value (the first at "
                          "flat index 3"), std::string::npos) << what;
    }
  }
  std::remove(path.c_str());
}

}  // namespace
}  // namespace muvla::model
