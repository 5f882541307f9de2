#include "model/tokenizer.h"

#include <cctype>
#include <set>

#include <nlohmann/json.hpp>

#include "core/error.h"

namespace muvla::model {

std::vector<std::string> Tokenizer::Split(const std::string& text) {
  std::vector<std::string> out;
  std::string word;
  auto flush = [&] {
    if (!word.empty()) out.push_back(word);
    word.clear();
  };
  for (unsigned char c : text) {
    if (std::isalnum(c) || c == '_' || c == '-' || c == '.') {
      word.push_back(char(std::tolower(c)));
    } else {
      flush();
      if (!std::isspace(c)) out.emplace_back(1, char(c));
      if (c == '\n') out.emplace_back("\\n");
    }
  }
  flush();
  // a trailing '.' belongs to punctuation, not to the word ("cube." -> "cube", ".")
  std::vector<std::string> split;
  for (std::string& w : out) {
    if (w.size() > 1 && w.back() == '.') {
      split.push_back(w.substr(0, w.size() - 1));
      split.emplace_back(".");
    } else {
      split.push_back(std::move(w));
    }
  }
  return split;
}

std::string Tokenizer::Prompt(const std::string& instruction) {
  std::string lower;
  for (unsigned char c : instruction) lower.push_back(char(std::tolower(c)));
  return "In: What action should the robot take to " + lower + "?\nOut:";
}

Tokenizer Tokenizer::Build(const std::vector<std::string>& texts, int capacity) {
  std::set<std::string> words;
  for (const std::string& text : texts)
    for (const std::string& w : Split(Prompt(text))) words.insert(w);
  Tokenizer t;
  t.words_ = {"<pad>", "<bos>", "<stop>", "<unk>"};
  for (const std::string& w : words) t.words_.push_back(w);
  MUVLA_CHECK(int(t.words_.size()) <= capacity,
              "tokenizer: the instructions need {} words but the model's vocab_size is {}; "
              "raise model.vocab_size",
              t.words_.size(), capacity);
  for (size_t i = 0; i < t.words_.size(); ++i) t.ids_[t.words_[i]] = int64_t(i);
  return t;
}

int64_t Tokenizer::Id(const std::string& word) const {
  auto it = ids_.find(word);
  return it == ids_.end() ? kUnk : it->second;
}

std::vector<int64_t> Tokenizer::EncodePrompt(const std::string& instruction, int max_tokens) const {
  std::vector<int64_t> ids;
  for (const std::string& w : Split(Prompt(instruction))) {
    if (int(ids.size()) == max_tokens) break;
    ids.push_back(Id(w));
  }
  return ids;
}

std::string Tokenizer::ToJson() const {
  nlohmann::json j;
  j["type"] = "muvla-word";
  j["words"] = words_;
  return j.dump();
}

Tokenizer Tokenizer::FromJson(const std::string& text, const std::string& source) {
  Tokenizer t;
  try {
    auto j = nlohmann::json::parse(text);
    MUVLA_CHECK(j.value("type", "") == "muvla-word", "{}: not a muvla-word tokenizer", source);
    t.words_ = j.at("words").get<std::vector<std::string>>();
  } catch (const nlohmann::json::exception& e) {
    MUVLA_FAIL("{}: bad tokenizer JSON: {}", source, e.what());
  }
  MUVLA_CHECK(t.words_.size() >= 4 && t.words_[0] == "<pad>" && t.words_[2] == "<stop>",
              "{}: tokenizer is missing its special tokens", source);
  for (size_t i = 0; i < t.words_.size(); ++i) t.ids_[t.words_[i]] = int64_t(i);
  return t;
}

}  // namespace muvla::model
