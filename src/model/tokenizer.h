// Word-level tokenizer for our own small backbones. The vocabulary is built from the training
// instructions, saved with the model (tokenizer.json) and fixed afterwards; unknown words map
// to <unk>. Special ids: 0 <pad>, 1 <bos>, 2 <stop> (STOP = "</s>"), 3 <unk>.
// Prompt template (OFT): "In: What action should the robot take to {instruction}?\nOut:"
// with the instruction lower-cased; the BOS is not part of the text tokens.
#pragma once

#include <cstdint>
#include <map>
#include <string>
#include <vector>

namespace muvla::model {

class Tokenizer {
 public:
  static constexpr int64_t kPad = 0, kBos = 1, kStop = 2, kUnk = 3;

  // Builds a vocabulary (sorted words, so the same texts give the same ids) of at most
  // `capacity` entries including the 4 specials. Throws Error if the texts need more.
  static Tokenizer Build(const std::vector<std::string>& texts, int capacity);
  static Tokenizer FromJson(const std::string& json, const std::string& source);
  std::string ToJson() const;

  static std::vector<std::string> Split(const std::string& text);  // lower-case words, punct
  static std::string Prompt(const std::string& instruction);
  // Prompt token ids (no BOS), truncated to max_tokens.
  std::vector<int64_t> EncodePrompt(const std::string& instruction, int max_tokens) const;
  int64_t Id(const std::string& word) const;
  int size() const { return int(words_.size()); }

 private:
  std::vector<std::string> words_;
  std::map<std::string, int64_t> ids_;
};

}  // namespace muvla::model
