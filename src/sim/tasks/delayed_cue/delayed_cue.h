// DelayedCue<N>: a procedural delayed-recall task with the same Task interface as the MuJoCo
// tasks, so collect -> train -> eval runs end to end in seconds without a simulator.
//
// World: a 2-D square [-1, 1]^2 seen from above. An agent (white dot) starts near (0, -0.8).
// Timeline (C, E ~ U{1..5} per episode, as the Remember* tasks):
//   t < C         cue:   one coloured square (the target colour) at the centre
//   C <= t < C+E  empty: nothing but the agent
//   t >= C+E      act:   N coloured squares on a row at y = 0.5, left to right in palette order
//                        (DelayedCueShuffled: a random permutation, so the policy must also
//                        find the remembered colour among the candidates)
// Actions are forced to zero while t < C+E. Action dims 0, 1 move the agent by 0.25 per step
// (clipped to [-1, 1]); the other dims are ignored. Success: agent within 0.1 of the candidate
// with the cue's colour and the last action's move below 0.02 (static). Horizon 25; success
// does not terminate. Observations: "base" (the whole square) and "wrist" (a 2x zoom centred
// on the agent), both image_size^2 RGB; proprio = [x, y, 0, 0, 0, 0, gripper = 1].
// Parameters: num_candidates, cue_steps / empty_steps (0 = random U{1..5}), image_size,
// horizon, shuffle (0/1). Expert: straight to the target at full speed, then hold still.
#pragma once

#include <memory>

#include "sim/task.h"

namespace muvla::sim {

std::unique_ptr<Task> MakeDelayedCueTask(int num_candidates, bool shuffle,
                                         const TaskParams& overrides);

template <int N, bool Shuffle = false>
std::unique_ptr<Task> MakeDelayedCue(const TaskParams& overrides) {
  return MakeDelayedCueTask(N, Shuffle, overrides);
}

}  // namespace muvla::sim
