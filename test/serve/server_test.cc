// The policy server's core against the in-process policy, and its message schema: every
// request decodes back from its encoding, every broken field is refused with its code and name,
// sessions belong to their client and time out, batched acts equal one-at-a-time queries, and
// a bad request among good ones changes nothing for the others.
#include <memory>
#include <string>
#include <vector>

#include <gtest/gtest.h>
#include <msgpack.hpp>
#include <nlohmann/json.hpp>

#include "eval/vla_policy.h"
#include "serve/protocol.h"
#include "serve/server.h"
#include "sim/task.h"
#include "train/checkpoint.h"

namespace muvla::serve {
namespace {

const std::string kRun = std::string(MUVLA_SOURCE_DIR) + "/models/recall/rc5-k2-ft";
const char* kTask = "RememberColor5-VLA-v0";

nlohmann::json Json(const std::string& reply) { return nlohmann::json::parse(ReplyToJson(reply)); }

std::string Act(const std::string& session, const core::Observation& obs, bool first, uint64_t id) {
  Request r;
  r.op = Op::kAct;
  r.id = id;
  r.session = session;
  r.is_first = first;
  r.obs = obs;
  return EncodeRequest(r);
}

std::string Simple(Op op, const std::string& session = "") {
  Request r;
  r.op = op;
  r.session = session;
  return EncodeRequest(r);
}

// A JSON value packed as msgpack (JSON binaries as msgpack bin).
void PackJson(msgpack::packer<msgpack::sbuffer>& pk, const nlohmann::json& j) {
  if (j.is_object()) {
    pk.pack_map(uint32_t(j.size()));
    for (auto it = j.begin(); it != j.end(); ++it) {
      pk.pack(it.key());
      PackJson(pk, it.value());
    }
  } else if (j.is_array()) {
    pk.pack_array(uint32_t(j.size()));
    for (const auto& e : j) PackJson(pk, e);
  } else if (j.is_binary()) {
    pk.pack_bin(uint32_t(j.get_binary().size()));
    pk.pack_bin_body(reinterpret_cast<const char*>(j.get_binary().data()), uint32_t(j.get_binary().size()));
  } else if (j.is_string()) {
    pk.pack(j.get<std::string>());
  } else if (j.is_boolean()) {
    pk.pack(j.get<bool>());
  } else if (j.is_number_unsigned()) {
    pk.pack(j.get<uint64_t>());
  } else if (j.is_number_integer()) {
    pk.pack(j.get<int64_t>());
  } else if (j.is_number()) {
    pk.pack(j.get<double>());
  } else {
    pk.pack_nil();
  }
}

std::string Packed(const nlohmann::json& j) {
  msgpack::sbuffer b;
  msgpack::packer<msgpack::sbuffer> pk(&b);
  PackJson(pk, j);
  return std::string(b.data(), b.size());
}

core::Observation SmallObservation() {
  core::Observation obs;
  obs.cameras.emplace_back("base", core::Image(2, 3, 3));
  obs.cameras[0].second.pixels[5] = 200;
  obs.proprio = {0.1f, -0.2f, 0.3f, 3.1f, 0, 0, 0.08f};
  obs.instruction = "touch the cube";
  obs.step = 4;
  obs.phase = "empty";
  return obs;
}

TEST(ServeProtocol, ARequestDecodesToWhatWasEncoded) {
  const core::Observation obs = SmallObservation();
  const std::string bytes = Act("abc", obs, true, 42);
  const Request r = DecodeRequest(bytes.data(), bytes.size(), Limits{});
  EXPECT_EQ(r.op, Op::kAct);
  EXPECT_EQ(r.id.value(), 42u);
  EXPECT_EQ(r.session, "abc");
  EXPECT_TRUE(r.is_first);
  ASSERT_EQ(r.obs.cameras.size(), 1u);
  EXPECT_EQ(r.obs.cameras[0].first, "base");
  EXPECT_EQ(r.obs.cameras[0].second, obs.cameras[0].second);
  EXPECT_EQ(r.obs.proprio, obs.proprio);
  EXPECT_EQ(r.obs.instruction, obs.instruction);
  EXPECT_EQ(r.obs.step, 4);
  EXPECT_EQ(r.obs.phase, "empty");
  for (Op op : {Op::kHello, Op::kReset}) {
    const std::string b = Simple(op);
    EXPECT_EQ(DecodeRequest(b.data(), b.size(), Limits{}).op, op);
  }
}

TEST(ServeProtocol, EachBrokenFieldIsRefusedWithItsCodeAndName) {
  const nlohmann::json image = {{"shape", {2, 3, 3}}, {"dtype", "uint8"},
                               {"data", nlohmann::json::binary(std::vector<uint8_t>(18, 7))}};
  const nlohmann::json good = {{"v", 1}, {"op", "act"}, {"session", "s"}, {"is_first", false},
                               {"obs", {{"images", {{"base", image}}},
                                        {"proprio", {0, 0, 0, 0, 0, 0, 0}},
                                        {"instruction", "x"}}}};
  struct Case {
    const char* what;
    std::string bytes;
    const char* code;
    const char* expected;
  };
  auto with = [&](const char* pointer, const nlohmann::json& value) {
    nlohmann::json j = good;
    j[nlohmann::json::json_pointer(pointer)] = value;
    return Packed(j);
  };
  auto without = [&](const char* parent, const char* key) {
    nlohmann::json j = good;
    j[nlohmann::json::json_pointer(parent)].erase(key);
    return Packed(j);
  };
  Limits small;
  small.max_request_bytes = 64;
  const std::vector<Case> cases = {
      {"garbage", "\xc1\xc1\xc1", kBadRequest, "not a msgpack message"},
      {"trailing", Packed(good) + "x", kBadRequest, "1 bytes after"},
      {"not a map", Packed(nlohmann::json::array({1, 2})), kBadRequest, "'request' must be a map"},
      {"version", with("/v", 2), kBadRequest, "protocol version 2"},
      {"no version", without("", "v"), kBadRequest, "lacks 'v'"},
      {"op", with("/op", "fly"), kBadRequest, "unknown op 'fly'"},
      {"unknown field", with("/extra", 1), kBadRequest, "unknown field 'extra'"},
      {"field of another op", Packed({{"v", 1}, {"op", "hello"}, {"session", "s"}}), kBadRequest,
       "'session' is not a field of op 'hello'"},
      {"is_first", with("/is_first", 1), kBadRequest, "'is_first' must be a boolean"},
      {"session", without("", "session"), kBadRequest, "lacks 'session'"},
      {"id", with("/id", -1), kBadRequest, "'id' must be an integer >= 0"},
      {"dtype", with("/obs/images/base/dtype", "float32"), kBadRequest, "'obs.images.base.dtype'"},
      {"shape", with("/obs/images/base/shape", {2, 3}), kBadRequest, "'obs.images.base.shape' must be [H, W, 3]"},
      {"huge", with("/obs/images/base/shape", {5000, 3, 3}), kBadRequest, "H and W in [1, 1024]"},
      {"data size", with("/obs/images/base/data", nlohmann::json::binary({1, 2})), kBadRequest,
       "has 2 bytes; shape [2, 3, 3] needs 18"},
      {"data type", with("/obs/images/base/data", "xx"), kBadRequest, "must be binary"},
      {"no camera", with("/obs/images", nlohmann::json::object()), kBadRequest, "0 cameras"},
      {"proprio", with("/obs/proprio", {1, 2}), kBadRequest, "'obs.proprio' must be an array of 7"},
      {"proprio type", with("/obs/proprio/3", "a"), kBadRequest, "'obs.proprio[3]' must be a number"},
      {"proprio beyond a float", with("/obs/proprio/5", 1e300), kBadRequest,
       "'obs.proprio[5]' is 1e+300 (beyond a 32-bit float)"},
      {"instruction", without("/obs", "instruction"), kBadRequest, "'obs' lacks 'instruction'"},
      {"obs field", with("/obs/depth", 1), kBadRequest, "'obs' has an unknown field 'depth'"},
  };
  for (const Case& c : cases) {
    try {
      DecodeRequest(c.bytes.data(), c.bytes.size(), Limits{});
      ADD_FAILURE() << c.what << ": accepted";
    } catch (const RequestError& e) {
      EXPECT_EQ(e.code(), c.code) << c.what;
      EXPECT_NE(std::string(e.what()).find(c.expected), std::string::npos)
          << c.what << ": '" << c.expected << "' not in: " << e.what();
    }
  }
  {
    const std::string b = Packed(good);  // the template itself is a valid request
    EXPECT_EQ(DecodeRequest(b.data(), b.size(), Limits{}).obs.cameras.at(0).second.pixels.at(17), 7);
  }
  try {
    const std::string b = Packed(good);
    DecodeRequest(b.data(), b.size(), small);
    ADD_FAILURE() << "oversized accepted";
  } catch (const RequestError& e) {
    EXPECT_EQ(e.code(), kTooLarge);
  }
}

class ServerTest : public ::testing::Test {
 protected:
  void SetUp() override {
    ck_ = std::make_shared<train::LoadedCheckpoint>(train::LoadCheckpoint(kRun));
    task_ = sim::MakeTask(kTask);
  }
  std::unique_ptr<PolicyServer> Server(int max_sessions, double timeout = 300) {
    ServerOptions o;
    o.max_sessions = max_sessions;
    o.session_timeout_s = timeout;
    return std::make_unique<PolicyServer>(std::make_unique<eval::VlaPolicy>(ck_, eval::VlaPolicyOptions{}), o);
  }
  std::string Open(PolicyServer& s, const std::string& client, double now = 0) {
    const nlohmann::json r = Json(s.Handle({{client, Simple(Op::kReset)}}, now).at(0));
    EXPECT_TRUE(r.at("ok").get<bool>()) << r.dump();
    return r.value("session", "");
  }
  std::shared_ptr<train::LoadedCheckpoint> ck_;
  std::unique_ptr<sim::Task> task_;
};

std::vector<float> ActionOf(const nlohmann::json& reply) {
  EXPECT_TRUE(reply.at("ok").get<bool>()) << reply.dump();
  return reply.value("action", std::vector<float>{});
}

TEST_F(ServerTest, BatchedSessionsAnswerAsTheInProcessPolicyOneAtATime) {
  auto server = Server(4);
  // three clients, three episodes; the server sees their queries in one batch per step
  const std::vector<std::string> clients = {"a", "b", "c"};
  std::vector<std::string> sessions;
  std::vector<std::unique_ptr<sim::Task>> tasks;
  std::vector<core::Observation> obs;
  for (size_t i = 0; i < clients.size(); ++i) {
    sessions.push_back(Open(*server, clients[i]));
    tasks.push_back(sim::MakeTask(kTask));
    obs.push_back(tasks[i]->Reset(100 + i));
  }
  // the reference: one in-process policy per client, one query at a time
  std::vector<std::unique_ptr<eval::VlaPolicy>> refs;
  for (size_t i = 0; i < clients.size(); ++i) {
    refs.push_back(std::make_unique<eval::VlaPolicy>(ck_, eval::VlaPolicyOptions{}));
    refs[i]->Reset(1);
    refs[i]->BeginEpisode(0);
  }
  float worst = 0;
  for (int t = 0; t < 12; ++t) {
    std::vector<PolicyServer::Message> batch;
    for (size_t i = 0; i < clients.size(); ++i)
      batch.push_back({clients[i], Act(sessions[i], obs[i], t == 0, uint64_t(t * 10 + i))});
    const std::vector<std::string> replies = server->Handle(batch, t);
    for (size_t i = 0; i < clients.size(); ++i) {
      const nlohmann::json r = Json(replies[i]);
      EXPECT_EQ(r.at("id").get<uint64_t>(), uint64_t(t * 10 + i));
      EXPECT_EQ(r.at("step").get<int64_t>(), t + 1);
      const std::vector<float> got = ActionOf(r);
      const core::Action want = refs[i]->Act({eval::PolicyInput{0, &obs[i], nullptr}})[0];
      ASSERT_EQ(got.size(), 7u);
      for (int a = 0; a < 7; ++a) worst = std::max(worst, std::abs(got[size_t(a)] - want[size_t(a)]));
      core::Action act;
      std::copy(got.begin(), got.end(), act.begin());
      obs[i] = tasks[i]->Step(act).observation;
    }
  }
  EXPECT_EQ(server->stats().forwards, 12);
  EXPECT_EQ(server->stats().largest_forward, 3);
  // a batch of 3 rounds differently from a batch of 1 (float sums in another order): ~1e-6
  EXPECT_LE(worst, 1e-5f) << "worst |server - in-process| action difference " << worst;
}

TEST_F(ServerTest, TwoQueriesOfOneSessionInABatchRunInOrder) {
  auto one = Server(2), two = Server(2);
  const core::Observation o0 = task_->Reset(7);
  const std::string s1 = Open(*one, "a"), s2 = Open(*two, "a");
  const std::vector<std::string> together =
      one->Handle({{"a", Act(s1, o0, true, 1)}, {"a", Act(s1, o0, false, 2)}}, 0);
  const std::string first = two->Handle({{"a", Act(s2, o0, true, 1)}}, 0)[0];
  const std::string second = two->Handle({{"a", Act(s2, o0, false, 2)}}, 0)[0];
  EXPECT_EQ(ActionOf(Json(together[0])), ActionOf(Json(first)));
  EXPECT_EQ(ActionOf(Json(together[1])), ActionOf(Json(second)));
  EXPECT_EQ(Json(together[1]).at("step").get<int>(), 2);
  EXPECT_EQ(one->stats().forwards, 2);
}

TEST_F(ServerTest, SessionsAreTheirClientsAndAreFreedByCloseTimeoutOrNotAtAll) {
  auto server = Server(2, /*timeout=*/10);
  const core::Observation o = task_->Reset(3);
  const std::string a = Open(*server, "alice", 0);
  const std::string b = Open(*server, "bob", 0);
  EXPECT_NE(a, b);
  // full
  const nlohmann::json full = Json(server->Handle({{"carol", Simple(Op::kReset)}}, 1)[0]);
  EXPECT_EQ(full.at("code"), kFull) << full.dump();
  // bob cannot use or close alice's session: to him it does not exist
  for (const std::string& req : {Act(a, o, true, 5), Simple(Op::kClose, a)}) {
    const nlohmann::json r = Json(server->Handle({{"bob", req}}, 2)[0]);
    EXPECT_EQ(r.at("code"), kUnknownSession) << r.dump();
  }
  EXPECT_TRUE(Json(server->Handle({{"alice", Act(a, o, true, 6)}}, 3)[0]).at("ok").get<bool>());
  // alice closes hers; it is gone, and its slot is free again
  EXPECT_TRUE(Json(server->Handle({{"alice", Simple(Op::kClose, a)}}, 4)[0]).at("ok").get<bool>());
  EXPECT_EQ(Json(server->Handle({{"alice", Act(a, o, false, 7)}}, 5)[0]).at("code"), kUnknownSession);
  const std::string c = Open(*server, "carol", 6);
  // bob vanished at t = 0: his session times out after 10 s, and a new client takes its slot
  EXPECT_EQ(server->Expire(9), 0);
  EXPECT_EQ(server->Expire(10.5), 1);
  EXPECT_EQ(Json(server->Handle({{"bob", Act(b, o, false, 8)}}, 11)[0]).at("code"), kUnknownSession);
  EXPECT_FALSE(Open(*server, "dave", 12).empty());
  EXPECT_EQ(server->open_sessions(), 2);
  EXPECT_EQ(server->stats().sessions_expired, 1);
}

TEST_F(ServerTest, ABadRequestAmongGoodOnesChangesNothingForTheOthers) {
  auto server = Server(2), ref = Server(2);
  const core::Observation o = task_->Reset(11);
  core::Observation one_camera = o;
  one_camera.cameras.pop_back();
  const std::string s = Open(*server, "a"), r = Open(*ref, "a");
  const std::vector<std::string> replies = server->Handle(
      {{"x", "\x93garbage"},
       {"a", Act(s, o, true, 1)},
       {"y", Act("nope", o, true, 2)},
       {"a", Act(s, one_camera, false, 3)},
       {"z", std::string(9 << 20, 'x')},
       {"a", Act(s, o, false, 4)}},
      0);
  EXPECT_EQ(Json(replies[0]).at("code"), kBadRequest);
  EXPECT_EQ(Json(replies[2]).at("code"), kUnknownSession);
  EXPECT_EQ(Json(replies[2]).at("id"), 2);
  EXPECT_EQ(Json(replies[3]).at("code"), kBadObservation);
  EXPECT_NE(Json(replies[3]).at("error").get<std::string>().find("takes 2 cameras"), std::string::npos);
  EXPECT_EQ(Json(replies[4]).at("code"), kTooLarge);
  const std::vector<std::string> clean = ref->Handle({{"a", Act(r, o, true, 1)}, {"a", Act(r, o, false, 4)}}, 0);
  EXPECT_EQ(ActionOf(Json(replies[1])), ActionOf(Json(clean[0])));
  EXPECT_EQ(ActionOf(Json(replies[5])), ActionOf(Json(clean[1])));
  EXPECT_EQ(Json(replies[5]).at("step"), 2);
  const nlohmann::json hello = Json(server->Handle({{"q", Simple(Op::kHello)}}, 1)[0]);
  EXPECT_EQ(hello.at("server"), "muvla");
  EXPECT_EQ(hello.at("protocol"), 1);
  EXPECT_EQ(hello.at("limits").at("max_sessions"), 2);
  EXPECT_EQ(hello.at("stats").at("acts"), 2);
  EXPECT_EQ(hello.at("stats").at("errors"), 4);
}

TEST(Serve, LoopbackAddresses) {
  for (const char* ok : {"tcp://127.0.0.1:5555", "tcp://localhost:1", "tcp://[::1]:9", "ipc:///tmp/x"})
    EXPECT_TRUE(IsLoopback(ok)) << ok;
  for (const char* remote : {"tcp://0.0.0.0:5555", "tcp://*:5555", "tcp://10.0.0.2:1", "tcp://127.0.0.1.evil:1"})
    EXPECT_FALSE(IsLoopback(remote)) << remote;
}

}  // namespace
}  // namespace muvla::serve
