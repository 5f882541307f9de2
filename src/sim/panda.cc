#include "sim/panda.h"

#include <algorithm>
#include <cmath>
#include <string>
#include <vector>

#include "core/error.h"

namespace muvla::sim {

namespace {

constexpr int kIkMaxIterations = 20;
constexpr double kIkTolerance = 1e-5;   // combined m / rad error norm
constexpr double kIkDamping = 0.02;     // λ of damped least squares
constexpr double kIkMaxStep = 0.2;      // rad per iteration, per joint

int Id(const mjModel* m, mjtObj type, const std::string& name) {
  const int id = mj_name2id(m, type, name.c_str());
  MUVLA_CHECK(id >= 0, "PandaIds: the model has no {} '{}'", int(type), name);
  return id;
}

double Clip(double v, double lo, double hi) { return std::min(hi, std::max(lo, v)); }

// q = qz(c) ⊗ qy(b) ⊗ qx(a): static XYZ Euler angles (R = Rz·Ry·Rx).
void EulerSxyzToQuat(const double e[3], mjtNum q[4]) {
  const mjtNum ax[3] = {1, 0, 0}, ay[3] = {0, 1, 0}, az[3] = {0, 0, 1};
  mjtNum qx[4], qy[4], qz[4], tmp[4];
  mju_axisAngle2Quat(qx, ax, e[0]);
  mju_axisAngle2Quat(qy, ay, e[1]);
  mju_axisAngle2Quat(qz, az, e[2]);
  mju_mulQuat(tmp, qy, qx);
  mju_mulQuat(q, qz, tmp);
}

// World-frame rotation vector taking `from` to `to` (to = exp(v) ⊗ from).
void RotationError(const mjtNum from[4], const mjtNum to[4], mjtNum v[3]) {
  mjtNum inv[4], err[4];
  mju_negQuat(inv, from);
  mju_mulQuat(err, to, inv);
  if (err[0] < 0) mju_scl(err, err, -1, 4);  // shortest way round
  mju_quat2Vel(v, err, 1.0);
}

}  // namespace

PandaIds PandaIds::FromModel(const mjModel* m) {
  PandaIds ids;
  for (int i = 0; i < kArmDof; ++i) {
    const int j = Id(m, mjOBJ_JOINT, "joint" + std::to_string(i + 1));
    ids.joint[i] = j;
    ids.qpos_adr[i] = m->jnt_qposadr[j];
    ids.dof_adr[i] = m->jnt_dofadr[j];
    ids.actuator[i] = Id(m, mjOBJ_ACTUATOR, "a" + std::to_string(i + 1));
  }
  for (int i = 0; i < 2; ++i) {
    const int j = Id(m, mjOBJ_JOINT, "finger_joint" + std::to_string(i + 1));
    ids.finger_qpos_adr[i] = m->jnt_qposadr[j];
    ids.finger_dof_adr[i] = m->jnt_dofadr[j];
    ids.actuator[kArmDof + i] = Id(m, mjOBJ_ACTUATOR, "f" + std::to_string(i + 1));
  }
  ids.tcp_site = Id(m, mjOBJ_SITE, "tcp");
  ids.base_camera = Id(m, mjOBJ_CAMERA, "base");
  ids.wrist_camera = Id(m, mjOBJ_CAMERA, "wrist");
  ids.hand_body = Id(m, mjOBJ_BODY, "hand");
  return ids;
}

std::array<double, kArmDof> PandaRestQpos() {
  return {0.0, 0.0, 0.0, -2.0 * M_PI / 3.0, 0.0, 2.0 * M_PI / 3.0, M_PI / 4.0};
}

TcpPose ReadTcp(const mjModel* m, const mjData* d, const PandaIds& ids) {
  TcpPose pose;
  for (int i = 0; i < 3; ++i) pose.pos[i] = d->site_xpos[3 * ids.tcp_site + i];
  mju_mat2Quat(pose.quat.data(), d->site_xmat + 9 * ids.tcp_site);
  return pose;
}

std::array<double, 3> QuatToRpy(const std::array<double, 4>& q) {
  const double w = q[0], x = q[1], y = q[2], z = q[3];
  const double roll = std::atan2(2 * (w * x + y * z), 1 - 2 * (x * x + y * y));
  const double pitch = std::asin(Clip(2 * (w * y - z * x), -1.0, 1.0));
  const double yaw = std::atan2(2 * (w * z + x * y), 1 - 2 * (y * y + z * z));
  return {roll, pitch, yaw};
}

core::Proprio ReadProprio(const mjModel* m, const mjData* d, const PandaIds& ids) {
  const TcpPose tcp = ReadTcp(m, d, ids);
  const auto rpy = QuatToRpy(tcp.quat);
  return {float(tcp.pos[0]), float(tcp.pos[1]), float(tcp.pos[2]), float(rpy[0]),
          float(rpy[1]),     float(rpy[2]),
          float(d->qpos[ids.finger_qpos_adr[0]] + d->qpos[ids.finger_qpos_adr[1]])};
}

double ArmMaxQvel(const mjData* d, const PandaIds& ids) {
  double v = 0;
  for (int i = 0; i < kArmDof; ++i) v = std::max(v, std::abs(d->qvel[ids.dof_adr[i]]));
  return v;
}

void ResetPanda(const mjModel* m, mjData* d, const PandaIds& ids, core::Rng* rng) {
  const auto rest = PandaRestQpos();
  for (int i = 0; i < kArmDof; ++i) {
    const double q = rest[i] + rng->Normal(0.0, kResetQposNoise);
    d->qpos[ids.qpos_adr[i]] = q;
    d->qvel[ids.dof_adr[i]] = 0;
    d->ctrl[ids.actuator[i]] = 0;
  }
  for (int i = 0; i < 2; ++i) {
    d->qpos[ids.finger_qpos_adr[i]] = kFingerHigh;
    d->qvel[ids.finger_dof_adr[i]] = 0;
    d->ctrl[ids.actuator[kArmDof + i]] = 0;
  }
}

std::array<double, 3> RotationActionBetween(const std::array<double, 4>& from,
                                            const std::array<double, 4>& to) {
  mjtNum v[3];
  RotationError(from.data(), to.data(), v);
  return {v[0] / kRotScale, v[1] / kRotScale, v[2] / kRotScale};
}

void ApplyEeDeltaPose(const mjModel* m, const mjData* d, mjData* scratch, const PandaIds& ids,
                      const core::Action& action, JointTargets* targets) {
  // --- the target pose, relative to the current TCP pose
  const TcpPose tcp = ReadTcp(m, d, ids);
  mjtNum target_pos[3];
  for (int i = 0; i < 3; ++i) target_pos[i] = tcp.pos[i] + Clip(action[i], -1, 1) * kPosScale;
  double rot[3] = {action[3], action[4], action[5]};
  const double norm = std::sqrt(rot[0] * rot[0] + rot[1] * rot[1] + rot[2] * rot[2]);
  const double scale = kRotScale / std::max(1.0, norm);
  for (double& r : rot) r *= scale;
  mjtNum delta[4], target_quat[4];
  EulerSxyzToQuat(rot, delta);
  mju_mulQuat(target_quat, delta, tcp.quat.data());

  // --- damped least squares IK on the scratch data, starting from the current joints
  mju_copy(scratch->qpos, d->qpos, m->nq);
  thread_local std::vector<mjtNum> jac_buffer;  // 6 × nv, reused (no allocation per step)
  jac_buffer.resize(size_t(6) * m->nv);
  mjtNum* jacp = jac_buffer.data();
  mjtNum* jacr = jacp + 3 * m->nv;
  for (int iter = 0; iter < kIkMaxIterations; ++iter) {
    mj_kinematics(m, scratch);
    mj_comPos(m, scratch);
    mjtNum err[6], cur_quat[4];
    for (int i = 0; i < 3; ++i) err[i] = target_pos[i] - scratch->site_xpos[3 * ids.tcp_site + i];
    mju_mat2Quat(cur_quat, scratch->site_xmat + 9 * ids.tcp_site);
    RotationError(cur_quat, target_quat, err + 3);
    if (mju_norm(err, 6) < kIkTolerance) break;
    mj_jacSite(m, scratch, jacp, jacr, ids.tcp_site);
    mjtNum jac[6 * kArmDof];
    for (int r = 0; r < 3; ++r) {
      for (int c = 0; c < kArmDof; ++c) {
        jac[r * kArmDof + c] = jacp[r * m->nv + ids.dof_adr[c]];
        jac[(r + 3) * kArmDof + c] = jacr[r * m->nv + ids.dof_adr[c]];
      }
    }
    mjtNum jjt[36];
    mju_mulMatMatT(jjt, jac, jac, 6, kArmDof, 6);
    for (int i = 0; i < 6; ++i) jjt[i * 6 + i] += kIkDamping * kIkDamping;
    mjtNum y[6];
    MUVLA_CHECK(mju_cholFactor(jjt, 6, 0) == 6, "ApplyEeDeltaPose: IK system not positive");
    mju_cholSolve(y, jjt, err, 6);
    mjtNum dq[kArmDof];
    mju_mulMatTVec(dq, jac, y, 6, kArmDof);
    for (int c = 0; c < kArmDof; ++c) {
      const int j = ids.joint[c];
      double q = scratch->qpos[ids.qpos_adr[c]] + Clip(dq[c], -kIkMaxStep, kIkMaxStep);
      q = Clip(q, m->jnt_range[2 * j], m->jnt_range[2 * j + 1]);
      scratch->qpos[ids.qpos_adr[c]] = q;
    }
  }
  for (int c = 0; c < kArmDof; ++c) (*targets)[c] = scratch->qpos[ids.qpos_adr[c]];
  const double g = Clip(action[6], -1, 1);
  const double finger = kFingerLow + (g + 1.0) * 0.5 * (kFingerHigh - kFingerLow);
  (*targets)[kArmDof] = finger;
  (*targets)[kArmDof + 1] = finger;
}

JointTargets CurrentJointTargets(const mjData* d, const PandaIds& ids) {
  JointTargets t{};
  for (int c = 0; c < kArmDof; ++c) t[c] = d->qpos[ids.qpos_adr[c]];
  for (int f = 0; f < 2; ++f) t[kArmDof + f] = d->qpos[ids.finger_qpos_adr[f]];
  return t;
}

void StepWithDrives(const mjModel* m, mjData* d, const PandaIds& ids, const JointTargets& targets) {
  mj_step1(m, d);
  for (int c = 0; c < kArmDof + 2; ++c) {
    const int qadr = c < kArmDof ? ids.qpos_adr[c] : ids.finger_qpos_adr[c - kArmDof];
    const int vadr = c < kArmDof ? ids.dof_adr[c] : ids.finger_dof_adr[c - kArmDof];
    const double damping = kDriveDamping * d->qvel[vadr];  // cancelled by the joint damping
    d->ctrl[ids.actuator[c]] = Clip(kDriveStiffness * (targets[c] - d->qpos[qadr]),
                                    -kDriveForceLimit + damping, kDriveForceLimit + damping);
  }
  for (int i = 0; i < kArmDof; ++i) d->qfrc_applied[ids.dof_adr[i]] = d->qfrc_bias[ids.dof_adr[i]];
  mj_step2(m, d);
}

}  // namespace muvla::sim
