// `muvla serve`: a trained checkpoint behind a socket, with one recurrent state per client
// session. The policy keeps max_sessions environment slots (eval::VlaPolicy); a session is
// one slot, created by a client's "reset", owned by that client alone (a request naming another
// client's session is answered as for an unknown one), advanced once per "act" query, and freed
// by "close" or after session_timeout_s without a request. Requests that arrive together are
// answered by one batched forward (acts of distinct sessions); a second act of the same session
// waits for the first. A bad request gets an error reply and changes nothing else.
//
// PolicyServer is the transport-free core (requests in, replies out), tested directly; Serve()
// runs it over a ZeroMQ ROUTER socket. The schema is serve/protocol.h.
#pragma once

#include <cstdint>
#include <functional>
#include <map>
#include <memory>
#include <random>
#include <string>
#include <vector>

#include "eval/vla_policy.h"
#include "serve/protocol.h"

namespace muvla::serve {

struct ServerOptions {
  Limits limits;
  int max_sessions = 64;            // recurrent states held at once
  double session_timeout_s = 300;   // a session without a request for this long is freed
  int max_batch = 64;               // requests taken per round
};

struct ServerStats {
  int64_t requests = 0;
  int64_t errors = 0;
  int64_t forwards = 0;     // batched policy calls
  int64_t acts = 0;         // act requests answered with an action
  int64_t largest_forward = 0;
  int64_t sessions_opened = 0;
  int64_t sessions_expired = 0;
};

class PolicyServer {
 public:
  PolicyServer(std::unique_ptr<eval::VlaPolicy> policy, const ServerOptions& options);

  struct Message {
    std::string client;  // the transport's identity of the sender
    std::string body;    // one msgpack request
  };
  // Answers requests that arrived together, one reply per request in their order. `now_s` is a
  // monotonic clock (sessions' idle time).
  std::vector<std::string> Handle(const std::vector<Message>& requests, double now_s);
  // Frees the sessions idle for longer than the timeout; how many.
  int Expire(double now_s);

  int open_sessions() const { return int(sessions_.size()); }
  const ServerStats& stats() const { return stats_; }
  const ServerOptions& options() const { return options_; }
  const eval::VlaPolicy& policy() const { return *policy_; }

 private:
  struct Session {
    std::string client;
    int slot = 0;
    int64_t queries = 0;
    double last_s = 0;
  };
  struct PendingAct {
    size_t index;  // into the batch's replies
    Session* session;
    Request request;
  };
  std::string NewSessionId();
  void Flush(std::vector<PendingAct>* group, std::vector<std::string>* replies);

  std::unique_ptr<eval::VlaPolicy> policy_;
  ServerOptions options_;
  std::map<std::string, Session> sessions_;
  std::vector<int> free_slots_;
  std::mt19937_64 ids_;
  ServerStats stats_;
};

// Serves `server` on a ZeroMQ ROUTER socket bound to `bind` (e.g. tcp://127.0.0.1:5555) until a
// stop signal (SIGINT, SIGTERM, SIGHUP) arrives; then throws core::Interrupted. Clients are
// DEALER or REQ sockets. A message larger than 4 × max_request_bytes (+ 1 MiB) closes its
// connection (ZMQ_MAXMSGSIZE); a smaller oversized one gets a too_large reply. `status` gets a
// line every `status_every_s` seconds when something changed.
void Serve(PolicyServer& server, const std::string& bind,
           const std::function<void(const std::string&)>& status, double status_every_s = 10);

// Whether `bind` listens on this machine only (tcp://127.0.0.1, tcp://localhost, tcp://[::1],
// ipc://, inproc://).
bool IsLoopback(const std::string& bind);

}  // namespace muvla::serve
