#include "serve/protocol.h"

#include <cmath>
#include <cstring>
#include <limits>
#include <vector>

#include <fmt/format.h>
#include <msgpack.hpp>
#include <nlohmann/json.hpp>

namespace muvla::serve {

namespace {

using Obj = msgpack::object;

[[noreturn]] void Bad(const std::string& message) { throw RequestError(kBadRequest, message); }

const char* TypeName(const Obj& o) {
  switch (o.type) {
    case msgpack::type::NIL: return "nil";
    case msgpack::type::BOOLEAN: return "a boolean";
    case msgpack::type::POSITIVE_INTEGER:
    case msgpack::type::NEGATIVE_INTEGER: return "an integer";
    case msgpack::type::FLOAT32:
    case msgpack::type::FLOAT64: return "a float";
    case msgpack::type::STR: return "a string";
    case msgpack::type::BIN: return "binary";
    case msgpack::type::ARRAY: return "an array";
    case msgpack::type::MAP: return "a map";
    default: return "an extension";
  }
}

[[noreturn]] void WrongType(const std::string& field, const char* want, const Obj& got) {
  Bad(fmt::format("'{}' must be {}, got {}", field, want, TypeName(got)));
}

std::string Str(const Obj& o, const std::string& field, size_t max) {
  if (o.type != msgpack::type::STR) WrongType(field, "a string", o);
  if (o.via.str.size > max) Bad(fmt::format("'{}' has {} bytes (at most {})", field, o.via.str.size, max));
  return std::string(o.via.str.ptr, o.via.str.size);
}

uint64_t Uint(const Obj& o, const std::string& field) {
  if (o.type != msgpack::type::POSITIVE_INTEGER) WrongType(field, "an integer >= 0", o);
  return o.via.u64;
}

bool Bool(const Obj& o, const std::string& field) {
  if (o.type != msgpack::type::BOOLEAN) WrongType(field, "a boolean", o);
  return o.via.boolean;
}

double Number(const Obj& o, const std::string& field) {
  double v = 0;
  switch (o.type) {
    case msgpack::type::FLOAT32:
    case msgpack::type::FLOAT64: v = o.via.f64; break;
    case msgpack::type::POSITIVE_INTEGER: v = double(o.via.u64); break;
    case msgpack::type::NEGATIVE_INTEGER: v = double(o.via.i64); break;
    default: WrongType(field, "a number", o);
  }
  if (!std::isfinite(v)) Bad(fmt::format("'{}' is {} (must be finite)", field, v));
  return v;
}

// The map's entries by key; every key a string, each once, each one of `allowed`.
std::map<std::string, const Obj*> Fields(const Obj& o, const std::string& field,
                                         std::initializer_list<const char*> allowed) {
  if (o.type != msgpack::type::MAP) WrongType(field, "a map", o);
  std::map<std::string, const Obj*> out;
  for (uint32_t i = 0; i < o.via.map.size; ++i) {
    const msgpack::object_kv& kv = o.via.map.ptr[i];
    if (kv.key.type != msgpack::type::STR) Bad(fmt::format("'{}' has a key that is {}, not a string", field, TypeName(kv.key)));
    const std::string key(kv.key.via.str.ptr, kv.key.via.str.size);
    bool known = false;
    for (const char* a : allowed) known = known || key == a;
    if (!known) {
      std::string names;
      for (const char* a : allowed) names += (names.empty() ? "" : ", ") + std::string(a);
      Bad(fmt::format("'{}' has an unknown field '{}' (fields: {})", field, key.substr(0, 64), names));
    }
    if (!out.emplace(key, &kv.val).second) Bad(fmt::format("'{}' has the field '{}' twice", field, key));
  }
  return out;
}

const Obj& Need(const std::map<std::string, const Obj*>& f, const char* key, const std::string& field) {
  const auto it = f.find(key);
  if (it == f.end()) Bad(fmt::format("'{}' lacks '{}'", field, key));
  return *it->second;
}

msgpack::object_handle Unpack(const void* data, size_t size, const Limits& limits) {
  if (size > limits.max_request_bytes)
    throw RequestError(kTooLarge, fmt::format("the request has {} bytes; this server takes at most {}",
                                              size, limits.max_request_bytes));
  // bounded containers and depth: a hostile request cannot make the unpacker allocate more
  // than a small multiple of its own size
  const msgpack::unpack_limit limit(/*array=*/64, /*map=*/64, /*str=*/limits.max_text_bytes,
                                    /*bin=*/limits.max_request_bytes, /*ext=*/0, /*depth=*/6);
  try {
    size_t offset = 0;
    msgpack::object_handle oh =
        msgpack::unpack(static_cast<const char*>(data), size, offset, nullptr, nullptr, limit);
    if (offset != size) Bad(fmt::format("{} bytes after the request's map", size - offset));
    return oh;
  } catch (const RequestError&) {
    throw;
  } catch (const std::exception& e) {
    Bad(fmt::format("not a msgpack message ({})", e.what()));
  }
}

core::Observation DecodeObservation(const Obj& o, const Limits& limits) {
  const auto f = Fields(o, "obs", {"images", "proprio", "instruction", "step", "phase"});
  core::Observation obs;
  const Obj& images = Need(f, "images", "obs");
  if (images.type != msgpack::type::MAP) WrongType("obs.images", "a map camera -> image", images);
  if (images.via.map.size < 1 || int(images.via.map.size) > limits.max_cameras)
    Bad(fmt::format("'obs.images' has {} cameras (1 to {})", images.via.map.size, limits.max_cameras));
  for (uint32_t i = 0; i < images.via.map.size; ++i) {
    const msgpack::object_kv& kv = images.via.map.ptr[i];
    const std::string cam = Str(kv.key, "obs.images key", limits.max_text_bytes);
    for (const auto& [name, img] : obs.cameras)
      if (name == cam) Bad(fmt::format("'obs.images' has camera '{}' twice", cam));
    const std::string at = "obs.images." + cam;
    const auto fi = Fields(kv.val, at, {"shape", "dtype", "data"});
    if (Str(Need(fi, "dtype", at), at + ".dtype", 16) != "uint8")
      Bad(fmt::format("'{}.dtype' must be \"uint8\"", at));
    const Obj& shape = Need(fi, "shape", at);
    if (shape.type != msgpack::type::ARRAY || shape.via.array.size != 3)
      Bad(fmt::format("'{}.shape' must be [H, W, 3]", at));
    uint64_t dims[3];
    for (int d = 0; d < 3; ++d) dims[d] = Uint(shape.via.array.ptr[d], fmt::format("{}.shape[{}]", at, d));
    if (dims[0] < 1 || dims[1] < 1 || dims[0] > uint64_t(limits.max_image_side) ||
        dims[1] > uint64_t(limits.max_image_side) || dims[2] != 3)
      Bad(fmt::format("'{}.shape' is [{}, {}, {}]: H and W in [1, {}], 3 channels", at, dims[0], dims[1],
                      dims[2], limits.max_image_side));
    const Obj& data = Need(fi, "data", at);
    if (data.type != msgpack::type::BIN) WrongType(at + ".data", "binary (H·W·3 bytes)", data);
    const uint64_t want = dims[0] * dims[1] * 3;
    if (data.via.bin.size != want)
      Bad(fmt::format("'{}.data' has {} bytes; shape [{}, {}, 3] needs {}", at, data.via.bin.size,
                      dims[0], dims[1], want));
    core::Image image(static_cast<int>(dims[0]), static_cast<int>(dims[1]), 3);
    std::memcpy(image.pixels.data(), data.via.bin.ptr, want);
    obs.cameras.emplace_back(cam, std::move(image));
  }
  const Obj& proprio = Need(f, "proprio", "obs");
  if (proprio.type != msgpack::type::ARRAY || proprio.via.array.size != uint32_t(core::kProprioDim))
    Bad(fmt::format("'obs.proprio' must be an array of {} numbers", core::kProprioDim));
  for (int i = 0; i < core::kProprioDim; ++i) {
    const std::string at = fmt::format("obs.proprio[{}]", i);
    const double v = Number(proprio.via.array.ptr[i], at);
    if (!(std::fabs(v) <= double(std::numeric_limits<float>::max())))  // 1e300: inf as a float
      Bad(fmt::format("'{}' is {} (beyond a 32-bit float)", at, v));
    obs.proprio[size_t(i)] = float(v);
  }
  obs.instruction = Str(Need(f, "instruction", "obs"), "obs.instruction", limits.max_text_bytes);
  if (f.count("step")) {
    const uint64_t step = Uint(*f.at("step"), "obs.step");
    if (step > 1u << 30) Bad(fmt::format("'obs.step' is {} (at most 2^30)", step));
    obs.step = int(step);
  }
  if (f.count("phase")) obs.phase = Str(*f.at("phase"), "obs.phase", limits.max_text_bytes);
  return obs;
}

using Packer = msgpack::packer<msgpack::sbuffer>;

// {"v": 1, "ok": ok[, "id": id]} and `extra` more fields, which the caller packs next.
void Header(Packer& pk, const std::optional<uint64_t>& id, bool ok, uint32_t extra) {
  pk.pack_map(2 + (id ? 1 : 0) + extra);
  pk.pack(std::string("v"));
  pk.pack(kProtocolVersion);
  pk.pack(std::string("ok"));
  pk.pack(ok);
  if (id) {
    pk.pack(std::string("id"));
    pk.pack(*id);
  }
}

std::string Bytes(const msgpack::sbuffer& b) { return std::string(b.data(), b.size()); }

nlohmann::json ToJson(const Obj& o) {
  switch (o.type) {
    case msgpack::type::NIL: return nullptr;
    case msgpack::type::BOOLEAN: return o.via.boolean;
    case msgpack::type::POSITIVE_INTEGER: return o.via.u64;
    case msgpack::type::NEGATIVE_INTEGER: return o.via.i64;
    case msgpack::type::FLOAT32:
    case msgpack::type::FLOAT64: return o.via.f64;
    case msgpack::type::STR: return std::string(o.via.str.ptr, o.via.str.size);
    case msgpack::type::BIN: return {{"bin_bytes", o.via.bin.size}};
    case msgpack::type::ARRAY: {
      nlohmann::json a = nlohmann::json::array();
      for (uint32_t i = 0; i < o.via.array.size; ++i) a.push_back(ToJson(o.via.array.ptr[i]));
      return a;
    }
    case msgpack::type::MAP: {
      nlohmann::json m = nlohmann::json::object();
      for (uint32_t i = 0; i < o.via.map.size; ++i)
        m[o.via.map.ptr[i].key.type == msgpack::type::STR
              ? std::string(o.via.map.ptr[i].key.via.str.ptr, o.via.map.ptr[i].key.via.str.size)
              : ToJson(o.via.map.ptr[i].key).dump()] = ToJson(o.via.map.ptr[i].val);
      return m;
    }
    default: return "ext";
  }
}

}  // namespace

Request DecodeRequest(const void* data, size_t size, const Limits& limits) {
  const msgpack::object_handle oh = Unpack(data, size, limits);
  const auto f = Fields(oh.get(), "request", {"v", "op", "id", "session", "obs", "is_first"});
  const uint64_t v = Uint(Need(f, "v", "request"), "v");
  if (v != uint64_t(kProtocolVersion))
    Bad(fmt::format("protocol version {}; this server speaks {}", v, kProtocolVersion));
  Request r;
  if (f.count("id")) r.id = Uint(*f.at("id"), "id");
  const std::string op = Str(Need(f, "op", "request"), "op", 16);
  auto only = [&](std::initializer_list<const char*> keys) {
    for (const auto& [key, value] : f) {
      bool ok = key == "v" || key == "op" || key == "id";
      for (const char* k : keys) ok = ok || key == k;
      if (!ok) Bad(fmt::format("'{}' is not a field of op '{}'", key, op));
    }
  };
  if (op == "hello") {
    r.op = Op::kHello;
    only({});
  } else if (op == "reset") {
    r.op = Op::kReset;
    only({});
  } else if (op == "close") {
    r.op = Op::kClose;
    only({"session"});
    r.session = Str(Need(f, "session", "request"), "session", limits.max_text_bytes);
  } else if (op == "act") {
    r.op = Op::kAct;
    only({"session", "obs", "is_first"});
    r.session = Str(Need(f, "session", "request"), "session", limits.max_text_bytes);
    r.is_first = Bool(Need(f, "is_first", "request"), "is_first");
    r.obs = DecodeObservation(Need(f, "obs", "request"), limits);
  } else {
    Bad(fmt::format("unknown op '{}' (hello, reset, act, close)", op));
  }
  return r;
}

std::optional<uint64_t> PeekRequestId(const void* data, size_t size, const Limits& limits) {
  try {
    const msgpack::object_handle oh = Unpack(data, size, limits);
    const Obj& o = oh.get();
    if (o.type != msgpack::type::MAP) return std::nullopt;
    for (uint32_t i = 0; i < o.via.map.size; ++i) {
      const msgpack::object_kv& kv = o.via.map.ptr[i];
      if (kv.key.type == msgpack::type::STR && std::string(kv.key.via.str.ptr, kv.key.via.str.size) == "id" &&
          kv.val.type == msgpack::type::POSITIVE_INTEGER)
        return kv.val.via.u64;
    }
  } catch (const RequestError&) {
  }
  return std::nullopt;
}

std::string EncodeError(const std::optional<uint64_t>& id, const std::string& code,
                        const std::string& message) {
  msgpack::sbuffer b;
  Packer pk(&b);
  Header(pk, id, false, 2);
  pk.pack(std::string("code"));
  pk.pack(code);
  pk.pack(std::string("error"));
  pk.pack(message);
  return Bytes(b);
}

std::string EncodeSessionReply(const std::optional<uint64_t>& id, const std::string& session) {
  msgpack::sbuffer b;
  Packer pk(&b);
  Header(pk, id, true, 1);
  pk.pack(std::string("session"));
  pk.pack(session);
  return Bytes(b);
}

std::string EncodeActionReply(const std::optional<uint64_t>& id, const core::Action& action,
                              int64_t step) {
  msgpack::sbuffer b;
  Packer pk(&b);
  Header(pk, id, true, 2);
  pk.pack(std::string("action"));
  pk.pack_array(core::kActionDim);
  for (float v : action) pk.pack_float(v);
  pk.pack(std::string("step"));
  pk.pack(step);
  return Bytes(b);
}

std::string EncodeOkReply(const std::optional<uint64_t>& id) {
  msgpack::sbuffer b;
  Packer pk(&b);
  Header(pk, id, true, 0);
  return Bytes(b);
}

std::string EncodeHelloReply(const std::optional<uint64_t>& id, const std::string& policy,
                             const std::map<std::string, double>& model, const Limits& limits,
                             int max_sessions, double session_timeout_s,
                             const std::map<std::string, int64_t>& stats) {
  msgpack::sbuffer b;
  Packer pk(&b);
  Header(pk, id, true, 6);
  pk.pack(std::string("server"));
  pk.pack(std::string("muvla"));
  pk.pack(std::string("protocol"));
  pk.pack(kProtocolVersion);
  pk.pack(std::string("policy"));
  pk.pack(policy);
  pk.pack(std::string("model"));
  pk.pack_map(uint32_t(model.size()));
  for (const auto& [k, v] : model) {
    pk.pack(k);
    pk.pack_double(v);
  }
  pk.pack(std::string("limits"));
  pk.pack_map(6);
  pk.pack(std::string("max_request_bytes"));
  pk.pack(uint64_t(limits.max_request_bytes));
  pk.pack(std::string("max_image_side"));
  pk.pack(limits.max_image_side);
  pk.pack(std::string("max_cameras"));
  pk.pack(limits.max_cameras);
  pk.pack(std::string("max_text_bytes"));
  pk.pack(uint64_t(limits.max_text_bytes));
  pk.pack(std::string("max_sessions"));
  pk.pack(max_sessions);
  pk.pack(std::string("session_timeout_s"));
  pk.pack_double(session_timeout_s);
  pk.pack(std::string("stats"));
  pk.pack_map(uint32_t(stats.size()));
  for (const auto& [k, v] : stats) {
    pk.pack(k);
    pk.pack(v);
  }
  return Bytes(b);
}

std::string EncodeRequest(const Request& r) {
  msgpack::sbuffer b;
  Packer pk(&b);
  const char* op = r.op == Op::kHello ? "hello" : r.op == Op::kReset ? "reset" : r.op == Op::kAct ? "act" : "close";
  const uint32_t n = 2 + (r.id ? 1 : 0) + (r.op == Op::kAct ? 3 : r.op == Op::kClose ? 1 : 0);
  pk.pack_map(n);
  pk.pack(std::string("v"));
  pk.pack(kProtocolVersion);
  pk.pack(std::string("op"));
  pk.pack(std::string(op));
  if (r.id) {
    pk.pack(std::string("id"));
    pk.pack(*r.id);
  }
  if (r.op == Op::kClose || r.op == Op::kAct) {
    pk.pack(std::string("session"));
    pk.pack(r.session);
  }
  if (r.op == Op::kAct) {
    pk.pack(std::string("is_first"));
    pk.pack(r.is_first);
    pk.pack(std::string("obs"));
    pk.pack_map(5);
    pk.pack(std::string("images"));
    pk.pack_map(uint32_t(r.obs.cameras.size()));
    for (const auto& [name, img] : r.obs.cameras) {
      pk.pack(name);
      pk.pack_map(3);
      pk.pack(std::string("shape"));
      pk.pack_array(3);
      pk.pack(img.height);
      pk.pack(img.width);
      pk.pack(img.channels);
      pk.pack(std::string("dtype"));
      pk.pack(std::string("uint8"));
      pk.pack(std::string("data"));
      pk.pack_bin(uint32_t(img.pixels.size()));
      pk.pack_bin_body(reinterpret_cast<const char*>(img.pixels.data()), uint32_t(img.pixels.size()));
    }
    pk.pack(std::string("proprio"));
    pk.pack_array(core::kProprioDim);
    for (float v : r.obs.proprio) pk.pack_float(v);
    pk.pack(std::string("instruction"));
    pk.pack(r.obs.instruction);
    pk.pack(std::string("step"));
    pk.pack(uint64_t(r.obs.step));
    pk.pack(std::string("phase"));
    pk.pack(r.obs.phase);
  }
  return Bytes(b);
}

std::string ReplyToJson(const std::string& reply) {
  const msgpack::object_handle oh = msgpack::unpack(reply.data(), reply.size());
  return ToJson(oh.get()).dump();
}

}  // namespace muvla::serve
