// The Policy interface: anything that turns observations into actions, batched over many
// environments (so a VLA answers every parallel environment in one forward pass).
#pragma once

#include <string>
#include <vector>

#include "core/observation.h"

namespace muvla::sim { class Task; }

namespace muvla::eval {

struct PolicyInput {
  int env = 0;                           // environment slot, 0..num_envs-1
  const core::Observation* observation;  // o_t
  sim::Task* task = nullptr;             // privileged access, for the scripted expert only
};

class Policy {
 public:
  virtual ~Policy() = default;
  virtual std::string name() const = 0;
  // Called once before a run with the number of environment slots.
  virtual void Reset(int num_envs) = 0;
  // A new episode starts in slot `env` (recurrent state reset, action queue cleared).
  virtual void BeginEpisode(int env) = 0;
  // One action per input, in the same order. Inputs hold distinct envs.
  virtual std::vector<core::Action> Act(const std::vector<PolicyInput>& inputs) = 0;
};

}  // namespace muvla::eval
