// Table 1 splits: membership and order as in the paper's table, split expansion of CLI task
// arguments, and the error for split tasks that are not registered yet.
#include "eval/splits.h"

#include <set>

#include <gtest/gtest.h>

#include "core/error.h"
#include "sim/task.h"

namespace muvla::eval {
namespace {

TEST(SplitsTest, MembershipFollowsThePaper) {
  const auto& splits = TableSplits();
  ASSERT_EQ(splits.size(), 3u);
  EXPECT_EQ(splits[0].id, "train");
  EXPECT_EQ(splits[0].tasks,
            (std::vector<std::string>{"ShellGamePush-VLA-v0", "InterceptMedium-VLA-v0",
                                      "TakeItBack-VLA-v0", "RememberColor5-VLA-v0",
                                      "RememberShapeAndColor3x3-VLA-v0"}));
  EXPECT_EQ(splits[1].id, "matched");
  EXPECT_EQ(splits[1].tasks.size(), 11u);
  EXPECT_EQ(splits[1].tasks.front(), "ShellGameTouch-VLA-v0");
  EXPECT_EQ(splits[1].tasks.back(), "RememberShapeAndColor5x3-VLA-v0");
  EXPECT_EQ(splits[2].id, "novel");
  EXPECT_EQ(splits[2].tasks.size(), 7u);
  EXPECT_EQ(splits[2].tasks.front(), "RememberShape3-VLA-v0");
  EXPECT_EQ(splits[2].tasks.back(), "RotateStrictPosNeg-VLA-v0");

  const auto all = SplitTasks("all");
  ASSERT_EQ(all.size(), 23u);
  EXPECT_EQ(std::set<std::string>(all.begin(), all.end()).size(), 23u);  // disjoint splits
  EXPECT_EQ(SplitTasks("TRAIN").size(), 5u);                             // case-insensitive
  EXPECT_THROW(SplitTasks("heldout"), core::Error);
}

TEST(SplitsTest, SplitOfTaskAndDisplayName) {
  EXPECT_EQ(SplitOfTask("takeitback-vla-v0"), "train");
  EXPECT_EQ(SplitOfTask("RememberColor9-VLA-v0"), "matched");
  EXPECT_EQ(SplitOfTask("RotateLenientPos-VLA-v0"), "novel");
  EXPECT_EQ(SplitOfTask("DelayedCue3-v0"), "");
  EXPECT_EQ(DisplayName("RememberShapeAndColor3x3-VLA-v0"), "RememberShapeAndColor3x3");
  EXPECT_EQ(DisplayName("DelayedCue3-v0"), "DelayedCue3");
}

TEST(SplitsTest, ResolvesCommaListsAndSplitsToRegisteredIds) {
  const auto ids = ResolveTaskList(
      {"delayedcue3-v0, RememberColor3-VLA-v0", "DelayedCue3-v0", "DelayedCue5-v0"});
  EXPECT_EQ(
      ids, (std::vector<std::string>{"DelayedCue3-v0", "RememberColor3-VLA-v0", "DelayedCue5-v0"}));
  EXPECT_THROW(ResolveTaskList({}), core::Error);
  EXPECT_THROW(ResolveTaskList({" , "}), core::Error);
  try {
    ResolveTaskList({"NoSuchTask-v0"});
    FAIL() << "unknown task accepted";
  } catch (const core::Error& e) {
    EXPECT_NE(std::string(e.what()).find("valid tasks"), std::string::npos) << e.what();
  }
}

TEST(SplitsTest, SplitWithUnregisteredTasksNamesEveryMissingOne) {
  std::set<std::string> registered;
  for (const auto& e : sim::Registry()) registered.insert(e.name);
  std::vector<std::string> missing;
  for (const auto& t : SplitTasks("all"))
    if (!registered.count(t)) missing.push_back(t);
  if (missing.empty()) {
    EXPECT_EQ(ResolveTaskList({"all"}).size(), 23u);
    return;
  }
  try {
    ResolveTaskList({"all"});
    FAIL() << "split with unregistered tasks accepted";
  } catch (const core::Error& e) {
    const std::string msg = e.what();
    EXPECT_NE(msg.find("not in the task registry yet"), std::string::npos) << msg;
    for (const auto& m : missing) EXPECT_NE(msg.find(m), std::string::npos) << m << ": " << msg;
  }
}

}  // namespace
TEST(SplitsTest, LiberoSuitesResolveToTheirRegisteredTasksAndStayOutOfTableOne) {
  for (const char* name : {"libero-spatial", "LIBERO-Object", "libero-goal", "libero-long"}) {
    EXPECT_TRUE(IsSuiteName(name)) << name;
    EXPECT_FALSE(IsSplitName(name)) << name;
    const std::vector<std::string> ids = SuiteTasks(name);
    ASSERT_EQ(ids.size(), 10u) << name;
    EXPECT_EQ(ResolveTaskList({name}), ids) << name;  // all registered
    for (const std::string& id : ids) {
      EXPECT_EQ(SplitOfTask(id), "") << id;
      EXPECT_EQ(sim::FindTask(id).name, id);
    }
  }
  EXPECT_EQ(SuiteTasks("libero-goal").front(), "LiberoGoal0-v0");
  EXPECT_EQ(SuiteTasks("libero-long").back(), "LiberoLong9-v0");
  const std::vector<std::string> all = SuiteTasks("libero");
  ASSERT_EQ(all.size(), 40u);
  EXPECT_EQ(all[10], "LiberoObject0-v0");
  // a suite and a task of it, in one list: each task once
  EXPECT_EQ(ResolveTaskList({"LiberoGoal3-v0,libero-goal"}).size(), 10u);
  EXPECT_EQ(SplitTasks("all").size(), 23u);  // Table 1 unchanged
  try {
    SuiteTasks("libero-kitchen");
    FAIL() << "unknown suite accepted";
  } catch (const core::Error& e) {
    EXPECT_NE(std::string(e.what()).find("valid suites"), std::string::npos) << e.what();
  }
}

}  // namespace muvla::eval
