// libFuzzer target for the JSON files of a checkpoint directory: config.json's "model" and
// "train" sections (ModelConfig / TrainConfig::FromJson), stats.json (NormStats::FromJson) and
// tokenizer.json (Tokenizer::FromJson). The first byte picks the parser. Contract: any bytes
// either parse or throw core::Error (never a nlohmann exception or a crash), and what parses
// writes back to JSON that parses to the same value.
#include <cstdint>
#include <cstdlib>
#include <string>

#include "core/error.h"
#include "data/stats.h"
#include "model/config.h"
#include "model/tokenizer.h"
#include "train/train_config.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  using namespace muvla;
  if (size == 0) return 0;
  const std::string text(reinterpret_cast<const char*>(data) + 1, size - 1);
  try {
    switch (data[0] % 4) {
      case 0: {
        const model::ModelConfig c = model::ModelConfig::FromJson(text, "config.json (model)");
        if (model::ModelConfig::FromJson(c.ToJson(), "again").ToJson() != c.ToJson()) std::abort();
        break;
      }
      case 1: {
        const train::TrainConfig c = train::TrainConfig::FromJson(text, "config.json (train)");
        if (train::TrainConfig::FromJson(c.ToJson(), "again").ToJson() != c.ToJson()) std::abort();
        break;
      }
      case 2: {
        const data::NormStats s = data::NormStats::FromJson(text, "stats.json");
        if (data::NormStats::FromJson(s.ToJson(), "again").ToJson() != s.ToJson()) std::abort();
        break;
      }
      default: {
        const model::Tokenizer t = model::Tokenizer::FromJson(text, "tokenizer.json");
        if (model::Tokenizer::FromJson(t.ToJson(), "again").ToJson() != t.ToJson()) std::abort();
        break;
      }
    }
  } catch (const core::Error&) {
  }
  return 0;
}
