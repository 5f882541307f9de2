// The message schema of `muvla serve` (docs/FORMATS.md, "Policy server"), version 1: every
// request and reply is one msgpack map. Decoding is the server's parser of outside input: it
// checks every field's type, every size against Limits, and refuses anything else with a
// RequestError that the server sends back (fuzz/serve_request_fuzz.cc).
//
// Requests ("id" is optional, any unsigned integer the client picks, echoed in the reply):
//   {"v": 1, "op": "hello"[, "id"]}
//   {"v": 1, "op": "reset"[, "id"]}                          a new session (a recurrent state)
//   {"v": 1, "op": "act", "session": s, "obs": OBS, "is_first": bool[, "id"]}
//   {"v": 1, "op": "close", "session": s[, "id"]}
//   OBS = {"images": {camera: {"shape": [H, W, 3], "dtype": "uint8", "data": bin}},
//          "proprio": [7 floats], "instruction": str[, "step": int][, "phase": str]}
// Replies: {"v": 1, "ok": true[, "id"], ...} with "session" (reset), "action": [7 floats] and
// "step" (act: the session's query count), the server's description (hello); or
// {"v": 1, "ok": false[, "id"], "code": CODE, "error": message}.
#pragma once

#include <cstddef>
#include <cstdint>
#include <map>
#include <optional>
#include <stdexcept>
#include <string>

#include "core/observation.h"

namespace muvla::serve {

constexpr int kProtocolVersion = 1;

struct Limits {
  size_t max_request_bytes = size_t(8) << 20;  // a request larger than this is refused
  int max_image_side = 1024;                   // pixels, each of H and W
  int max_cameras = 8;
  size_t max_text_bytes = 4096;                // instruction, phase, session id
};

// Why a request was refused; `code` is one of the reply codes below.
class RequestError : public std::runtime_error {
 public:
  RequestError(std::string code, const std::string& message)
      : std::runtime_error(message), code_(std::move(code)) {}
  const std::string& code() const { return code_; }

 private:
  std::string code_;
};

// Reply codes.
constexpr const char* kBadRequest = "bad_request";          // not a valid request of this schema
constexpr const char* kTooLarge = "too_large";              // over Limits::max_request_bytes
constexpr const char* kUnknownSession = "unknown_session";  // never created, closed, timed out,
                                                            // or another client's
constexpr const char* kFull = "full";                       // every session slot is taken
constexpr const char* kBadObservation = "bad_observation";  // well-formed, but not this model's
constexpr const char* kInternal = "internal";

enum class Op { kHello, kReset, kAct, kClose };

struct Request {
  Op op = Op::kHello;
  std::optional<uint64_t> id;
  std::string session;  // act, close
  bool is_first = false;
  core::Observation obs;  // act
};

// The request in `data`. Throws RequestError (kTooLarge, kBadRequest) naming the field.
Request DecodeRequest(const void* data, size_t size, const Limits& limits);
// The request's "id" when the bytes hold a map with one, for the error reply of a request that
// does not decode.
std::optional<uint64_t> PeekRequestId(const void* data, size_t size, const Limits& limits);

// Replies.
std::string EncodeError(const std::optional<uint64_t>& id, const std::string& code,
                        const std::string& message);
std::string EncodeSessionReply(const std::optional<uint64_t>& id, const std::string& session);
std::string EncodeActionReply(const std::optional<uint64_t>& id, const core::Action& action,
                              int64_t step);
std::string EncodeOkReply(const std::optional<uint64_t>& id);
// hello: {"server": "muvla", "protocol": 1, "policy", "model": {string: number}, "limits": {...},
// "stats": {string: integer}} (the server's counters so far)
std::string EncodeHelloReply(const std::optional<uint64_t>& id, const std::string& policy,
                             const std::map<std::string, double>& model, const Limits& limits,
                             int max_sessions, double session_timeout_s,
                             const std::map<std::string, int64_t>& stats);

// A request (for the C++ tests and the fuzz corpus; the Python client has its own).
std::string EncodeRequest(const Request& request);

// A reply decoded into JSON (tests and tools): the msgpack map as a JSON object.
std::string ReplyToJson(const std::string& reply);

}  // namespace muvla::serve
