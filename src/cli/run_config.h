// Run files: one TOML file per training condition with [model] and [train] tables (see
// configs/). --set key=value overrides any value (the value is TOML: 8, 0.1, "ema", true).
// Unknown keys are an error naming the file and the key. "[run] base = 'file.toml'" loads that
// file (relative to this one) first; this file's values override it.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "model/config.h"
#include "train/train_config.h"

namespace muvla::cli {

struct RunConfig {
  std::string source;
  std::string name;  // [run] name, defaults to the file stem
  model::ModelConfig model;
  train::TrainConfig train;
};

RunConfig LoadRunConfig(const std::string& path, const std::vector<std::string>& overrides);
std::string RunConfigJson(const RunConfig& config);
// The aligned table of every resolved setting printed at start-up.
void PrintResolvedConfig(const RunConfig& config, size_t episodes, int64_t steps);

}  // namespace muvla::cli
