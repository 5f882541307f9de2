// libFuzzer target for TOML run files (cli::LoadRunConfig: toml++, the `base` chain, --set
// overrides, every typed getter, the model and train config checks). Contract: any bytes either
// load or throw core::Error; a loaded config's JSON form reads back through the checkpoint
// config parsers to the same config.
#include <cstdint>
#include <cstdlib>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "cli/run_config.h"
#include "core/error.h"
#include "fuzz_file.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  using namespace muvla;
  // the first line, when it starts with "#set ", is one --set assignment
  std::string text(reinterpret_cast<const char*>(data), size);
  std::vector<std::string> overrides;
  if (text.rfind("#set ", 0) == 0) {
    const size_t eol = text.find('\n');
    overrides.push_back(text.substr(5, eol == std::string::npos ? std::string::npos : eol - 5));
  }
  const fuzz::InputFile in(data, size);
  cli::RunConfig rc;
  try {
    rc = cli::LoadRunConfig(in.path(), overrides);
  } catch (const core::Error&) {
    return 0;
  }
  const model::ModelConfig m = model::ModelConfig::FromJson(rc.model.ToJson(), "model");
  const train::TrainConfig t = train::TrainConfig::FromJson(rc.train.ToJson(), "train");
  if (m.ToJson() != rc.model.ToJson() || t.ToJson() != rc.train.ToJson()) std::abort();
  (void)nlohmann::json::parse(cli::RunConfigJson(rc));
  return 0;
}
