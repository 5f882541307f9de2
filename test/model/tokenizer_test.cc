#include "model/tokenizer.h"

#include <gtest/gtest.h>

#include "core/error.h"

namespace muvla::model {
namespace {

TEST(Tokenizer, BuildEncodeRoundTrip) {
  Tokenizer t = Tokenizer::Build({"Touch the red cube.", "Push the cup"}, 64);
  std::vector<int64_t> ids = t.EncodePrompt("Touch the red cube.", 64);
  ASSERT_FALSE(ids.empty());
  for (int64_t id : ids) EXPECT_NE(id, Tokenizer::kUnk);
  // "in : what action should the robot take to touch the blue cube ? \n out :"
  std::vector<int64_t> other = t.EncodePrompt("touch the blue cube", 64);
  ASSERT_EQ(other.size(), ids.size() - 1);  // "cube." splits into "cube" "."
  EXPECT_EQ(other[9], t.Id("touch"));
  EXPECT_EQ(other[11], Tokenizer::kUnk);  // "blue" is not in the vocabulary
  Tokenizer back = Tokenizer::FromJson(t.ToJson(), "test");
  EXPECT_EQ(back.EncodePrompt("Push the cup", 64), t.EncodePrompt("Push the cup", 64));
  EXPECT_EQ(t.Id("zebra"), Tokenizer::kUnk);
  EXPECT_EQ(t.EncodePrompt("Push the cup", 3).size(), 3u);
}

TEST(Tokenizer, CapacityErrorIsClear) {
  try {
    Tokenizer::Build({"a b c d e f g h i j k l m n o p"}, 8);
    FAIL() << "expected an error";
  } catch (const core::Error& e) {
    EXPECT_NE(std::string(e.what()).find("vocab_size"), std::string::npos) << e.what();
  }
}

TEST(Tokenizer, PromptTemplate) {
  EXPECT_EQ(Tokenizer::Prompt("Pick The Cube"),
            "In: What action should the robot take to pick the cube?\nOut:");
}

}  // namespace
}  // namespace muvla::model
