#include "serve/server.h"

#include <cerrno>
#include <chrono>
#include <cstring>

#include <fmt/format.h>
#include <zmq.hpp>

#include "core/error.h"
#include "core/process.h"

namespace muvla::serve {

PolicyServer::PolicyServer(std::unique_ptr<eval::VlaPolicy> policy, const ServerOptions& options)
    : policy_(std::move(policy)), options_(options), ids_(std::random_device{}()) {
  MUVLA_CHECK(policy_ != nullptr, "PolicyServer: no policy");
  MUVLA_CHECK(options_.max_sessions >= 1, "serve: max_sessions must be >= 1, got {}",
              options_.max_sessions);
  MUVLA_CHECK(options_.session_timeout_s > 0, "serve: the session timeout must be > 0 s, got {}",
              options_.session_timeout_s);
  MUVLA_CHECK(options_.max_batch >= 1, "serve: max_batch must be >= 1, got {}", options_.max_batch);
  policy_->Reset(options_.max_sessions);
  for (int s = options_.max_sessions - 1; s >= 0; --s) free_slots_.push_back(s);
}

std::string PolicyServer::NewSessionId() {
  while (true) {
    const std::string id = fmt::format("{:016x}{:016x}", ids_(), ids_());
    if (sessions_.count(id) == 0) return id;
  }
}

int PolicyServer::Expire(double now_s) {
  int n = 0;
  for (auto it = sessions_.begin(); it != sessions_.end();) {
    if (now_s - it->second.last_s > options_.session_timeout_s) {
      free_slots_.push_back(it->second.slot);
      it = sessions_.erase(it);
      ++n;
    } else {
      ++it;
    }
  }
  stats_.sessions_expired += n;
  return n;
}

void PolicyServer::Flush(std::vector<PendingAct>* group, std::vector<std::string>* replies) {
  if (group->empty()) return;
  std::vector<eval::PolicyInput> inputs;
  for (PendingAct& p : *group) inputs.push_back({p.session->slot, &p.request.obs, nullptr});
  try {
    for (PendingAct& p : *group)
      if (p.request.is_first) policy_->BeginEpisode(p.session->slot);
    const std::vector<core::Action> actions = policy_->Act(inputs);
    for (size_t i = 0; i < group->size(); ++i) {
      PendingAct& p = (*group)[i];
      ++p.session->queries;
      (*replies)[p.index] = EncodeActionReply(p.request.id, actions[i], p.session->queries);
    }
    ++stats_.forwards;
    stats_.acts += int64_t(group->size());
    stats_.largest_forward = std::max<int64_t>(stats_.largest_forward, int64_t(group->size()));
  } catch (const std::exception& e) {  // the forward failed for all of them; the server goes on
    for (PendingAct& p : *group) {
      (*replies)[p.index] = EncodeError(p.request.id, kInternal, e.what());
      ++stats_.errors;
    }
  }
  group->clear();
}

std::vector<std::string> PolicyServer::Handle(const std::vector<Message>& requests, double now_s) {
  std::vector<std::string> replies(requests.size());
  std::vector<PendingAct> group;
  const model::ModelConfig& model = policy_->checkpoint().model_config;
  auto in_group = [&](const std::string& session) {
    for (const PendingAct& p : group)
      if (p.request.session == session) return true;
    return false;
  };
  for (size_t i = 0; i < requests.size(); ++i) {
    const Message& m = requests[i];
    ++stats_.requests;
    std::optional<uint64_t> id;
    try {
      Request r = DecodeRequest(m.body.data(), m.body.size(), options_.limits);
      id = r.id;
      // a session is its creator's: any other client is told it does not exist
      auto owned = [&]() -> Session& {
        auto it = sessions_.find(r.session);
        if (it == sessions_.end() || it->second.client != m.client)
          throw RequestError(kUnknownSession,
                             fmt::format("no session '{}' (never opened, closed, or idle for more "
                                         "than {} s)", r.session.substr(0, 64),
                                         options_.session_timeout_s));
        it->second.last_s = now_s;
        return it->second;
      };
      switch (r.op) {
        case Op::kHello: {
          std::map<std::string, double> desc = {
              {"memory_tokens", double(model.memory_tokens)},
              {"cameras", double(model.num_cameras)},
              {"image_size", double(model.image_size)},
              {"chunk", double(model.chunk)},
              {"chunk_exec", double(policy_->options().chunk_exec)},
              {"step", double(policy_->checkpoint().step)}};
          const std::map<std::string, int64_t> counters = {
              {"requests", stats_.requests},         {"errors", stats_.errors},
              {"forwards", stats_.forwards},         {"acts", stats_.acts},
              {"largest_forward", stats_.largest_forward},
              {"sessions_open", int64_t(sessions_.size())},
              {"sessions_opened", stats_.sessions_opened},
              {"sessions_expired", stats_.sessions_expired}};
          replies[i] = EncodeHelloReply(r.id, policy_->name(), desc, options_.limits,
                                        options_.max_sessions, options_.session_timeout_s, counters);
          break;
        }
        case Op::kReset: {
          if (free_slots_.empty()) Expire(now_s);
          if (free_slots_.empty())
            throw RequestError(kFull, fmt::format("all {} sessions are in use; close one or wait "
                                                  "for an idle one to time out ({} s)",
                                                  options_.max_sessions, options_.session_timeout_s));
          Session s;
          s.client = m.client;
          s.slot = free_slots_.back();
          s.last_s = now_s;
          free_slots_.pop_back();
          const std::string sid = NewSessionId();
          // the slot's state starts fresh: M_init, no queued actions
          policy_->BeginEpisode(s.slot);
          sessions_.emplace(sid, s);
          ++stats_.sessions_opened;
          replies[i] = EncodeSessionReply(r.id, sid);
          break;
        }
        case Op::kClose: {
          if (in_group(r.session)) Flush(&group, &replies);
          Session& s = owned();
          free_slots_.push_back(s.slot);
          sessions_.erase(r.session);
          replies[i] = EncodeOkReply(r.id);
          break;
        }
        case Op::kAct: {
          if (int(r.obs.cameras.size()) != model.num_cameras)
            throw RequestError(kBadObservation,
                               fmt::format("the model takes {} cameras, the observation has {}",
                                           model.num_cameras, r.obs.cameras.size()));
          for (const auto& [name, img] : r.obs.cameras)
            if (img.height < 8 || img.width < 8)
              throw RequestError(kBadObservation, fmt::format("camera '{}' is {}×{}: at least 8×8",
                                                              name, img.height, img.width));
          if (in_group(r.session)) Flush(&group, &replies);  // its previous query first
          Session& s = owned();
          group.push_back({i, &s, std::move(r)});
          break;
        }
      }
    } catch (const RequestError& e) {
      if (!id) id = PeekRequestId(m.body.data(), m.body.size(), options_.limits);
      replies[i] = EncodeError(id, e.code(), e.what());
      ++stats_.errors;
    } catch (const std::exception& e) {
      replies[i] = EncodeError(id, kInternal, e.what());
      ++stats_.errors;
    }
  }
  Flush(&group, &replies);
  return replies;
}

bool IsLoopback(const std::string& bind) {
  for (const char* p : {"ipc://", "inproc://", "tcp://127.0.0.1:", "tcp://localhost:", "tcp://[::1]:"})
    if (bind.rfind(p, 0) == 0) return true;
  return false;
}

void Serve(PolicyServer& server, const std::string& bind,
           const std::function<void(const std::string&)>& status, double status_every_s) {
  core::StopSignals stop;
  zmq::context_t ctx(1);
  zmq::socket_t sock(ctx, zmq::socket_type::router);
  const int64_t hard = int64_t(server.options().limits.max_request_bytes) * 4 + (int64_t(1) << 20);
  sock.set(zmq::sockopt::maxmsgsize, hard);
  sock.set(zmq::sockopt::linger, 0);
  try {
    sock.bind(bind);
  } catch (const zmq::error_t& e) {
    MUVLA_FAIL("serve: cannot listen on {}: {}", bind, e.what());
  }
  const auto t0 = std::chrono::steady_clock::now();
  auto now = [&] { return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count(); };
  double last_expire = 0, last_status = 0;
  int64_t last_requests = -1;
  struct Envelope {
    std::vector<zmq::message_t> frames;  // identity[, empty delimiter]
  };
  std::vector<Envelope> envelopes;
  std::vector<PolicyServer::Message> batch;
  while (core::StopSignals::received() == 0) {
    zmq::pollitem_t item{sock.handle(), 0, ZMQ_POLLIN, 0};
    try {
      zmq::poll(&item, 1, std::chrono::milliseconds(100));
    } catch (const zmq::error_t& e) {
      if (e.num() != EINTR) throw;  // a stop signal: the loop's condition ends it
      continue;
    }
    envelopes.clear();
    batch.clear();
    while (int(batch.size()) < server.options().max_batch) {
      std::vector<zmq::message_t> frames;
      zmq::message_t frame;
      if (!sock.recv(frame, zmq::recv_flags::dontwait)) break;
      frames.push_back(std::move(frame));
      while (frames.back().more()) {
        zmq::message_t next;
        if (!sock.recv(next, zmq::recv_flags::none)) break;
        frames.push_back(std::move(next));
      }
      // [identity, body] from a DEALER, [identity, "", body] from a REQ
      if (frames.size() < 2 || frames.size() > 3 || (frames.size() == 3 && frames[1].size() != 0))
        continue;  // not a request envelope: nothing to answer to
      Envelope env;
      for (size_t f = 0; f + 1 < frames.size(); ++f) env.frames.push_back(std::move(frames[f]));
      batch.push_back({env.frames[0].to_string(), frames.back().to_string()});
      envelopes.push_back(std::move(env));
    }
    if (!batch.empty()) {
      const std::vector<std::string> replies = server.Handle(batch, now());
      for (size_t i = 0; i < replies.size(); ++i) {
        for (zmq::message_t& f : envelopes[i].frames) sock.send(f, zmq::send_flags::sndmore);
        sock.send(zmq::buffer(replies[i]), zmq::send_flags::dontwait);
      }
    }
    const double t = now();
    if (t - last_expire >= 1) {
      server.Expire(t);
      last_expire = t;
    }
    if (status && t - last_status >= status_every_s && server.stats().requests != last_requests) {
      const ServerStats& s = server.stats();
      status(fmt::format("{} sessions open; {} requests, {} errors, {} acts in {} forwards "
                         "(largest {})", server.open_sessions(), s.requests, s.errors, s.acts,
                         s.forwards, s.largest_forward));
      last_status = t;
      last_requests = s.requests;
    }
  }
  const int sig = core::StopSignals::received();
  throw core::Interrupted(fmt::format("serve: stopped by signal {}", sig), sig);
}

}  // namespace muvla::serve
