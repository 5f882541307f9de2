#include "sim/scene.h"

#include <cstdio>
#include <map>
#include <memory>
#include <mutex>

#include <fmt/format.h>

#include "core/error.h"
#include "core/log.h"

namespace muvla::sim {

namespace {

// The robot. Numbers: formats-and-platform §9.8 (kinematic chain, limits) and spec §1.2
// (drives). Link masses are the published Panda values rounded; capsule radii are muvla's
// choice. Only the wrist links, the hand, the wrist camera's housing (a 2 cm sphere around the
// camera: the camera never comes closer than its radius to a surface, twice the 1 cm near
// plane, so it cannot look into or through an object) and the fingers collide (with the table
// and objects).
constexpr const char* kPandaXml = R"(
    <body name="link0" pos="-0.615 0 0">
      <geom class="visual_arm" type="cylinder" size="0.06 0.07" pos="0 0 0.07"/>
      <body name="link1" pos="0 0 0.333">
        <inertial pos="0 -0.04 -0.1" mass="4.97" diaginertia="0.70 0.70 0.009"/>
        <joint name="joint1" class="arm" range="-2.8973 2.8973"/>
        <geom class="visual_arm" type="capsule" fromto="0 0 -0.19 0 0 -0.02" size="0.06"/>
        <body name="link2" quat="0.7071068 -0.7071068 0 0">
          <inertial pos="0 -0.07 0.03" mass="0.646" diaginertia="0.008 0.028 0.025"/>
          <joint name="joint2" class="arm" range="-1.7628 1.7628"/>
          <geom class="visual_arm" type="capsule" fromto="0 0 -0.06 0 0 0.06" size="0.06"/>
          <geom class="visual_arm" type="capsule" fromto="0 0 0 0 -0.2 0" size="0.06"/>
          <body name="link3" pos="0 -0.316 0" quat="0.7071068 0.7071068 0 0">
            <inertial pos="0.044 0.025 -0.038" mass="3.228" diaginertia="0.037 0.036 0.011"/>
            <joint name="joint3" class="arm" range="-2.8973 2.8973"/>
            <geom class="visual_arm" type="capsule" fromto="0 0 -0.2 0 0 -0.06" size="0.055"/>
            <geom class="visual_arm" type="capsule" fromto="0 0 0 0.0825 0 0" size="0.05"/>
            <body name="link4" pos="0.0825 0 0" quat="0.7071068 0.7071068 0 0">
              <inertial pos="-0.039 0.040 0.028" mass="3.587" diaginertia="0.026 0.019 0.029"/>
              <joint name="joint4" class="arm" range="-3.0718 -0.0698"/>
              <geom class="visual_arm" type="capsule" fromto="0 0 -0.06 0 0 0.06" size="0.055"/>
              <geom class="visual_arm" type="capsule" fromto="0 0 0 -0.0825 0.08 0" size="0.05"/>
              <body name="link5" pos="-0.0825 0.384 0" quat="0.7071068 -0.7071068 0 0">
                <inertial pos="0 0.04 -0.11" mass="1.226" diaginertia="0.036 0.033 0.009"/>
                <joint name="joint5" class="arm" range="-2.8973 2.8973"/>
                <geom class="visual_arm" type="capsule" fromto="0 0 -0.25 0 0 -0.03" size="0.05"/>
                <body name="link6" quat="0.7071068 0.7071068 0 0">
                  <inertial pos="0.051 0.009 0.011" mass="1.666" diaginertia="0.002 0.004 0.005"/>
                  <joint name="joint6" class="arm" range="-0.0175 3.7525"/>
                  <geom class="wrist_arm" type="capsule" fromto="0 0 -0.04 0 0 0.03" size="0.05"/>
                  <geom class="wrist_arm" type="capsule" fromto="0 0 0 0.088 0 0" size="0.045"/>
                  <body name="link7" pos="0.088 0 0" quat="0.7071068 0.7071068 0 0">
                    <inertial pos="0 0 0.08" mass="0.735" diaginertia="0.013 0.010 0.006"/>
                    <joint name="joint7" class="arm" range="-2.8973 2.8973"/>
                    <geom class="wrist_arm" type="capsule" fromto="0 0 0.01 0 0 0.09" size="0.045"/>
                    <body name="hand" pos="0 0 0.107" quat="0.9238795 0 0 -0.3826834">
                      <inertial pos="0 0 0.03" mass="0.73" diaginertia="0.001 0.0025 0.0017"/>
                      <geom class="wrist_arm" type="box" size="0.025 0.09 0.025" pos="0 0 0.03"/>
                      <geom class="wrist_arm" type="cylinder" size="0.03 0.01" pos="0 0 0.0"/>
                      <site name="tcp" pos="0 0 0.1034" size="0.005" group="4"/>
                      <camera name="wrist" pos="0.05 0 0.03" xyaxes="0 1 0 0.959 0 0.282"
                              fovy="90"/>
                      <geom name="wrist_camera_housing" class="wrist_arm" type="sphere"
                            size="0.02" pos="0.05 0 0.03"/>
                      <body name="left_finger" pos="0 0 0.0584">
                        <inertial pos="0 0.01 0.027" mass="0.015" diaginertia="2e-6 2e-6 1e-6"/>
                        <joint name="finger_joint1" class="finger"/>
                        <geom class="finger_pad" type="box" size="0.01 0.008 0.027"
                              pos="0 0.008 0.027"/>
                      </body>
                      <body name="right_finger" pos="0 0 0.0584" quat="0 0 0 1">
                        <inertial pos="0 0.01 0.027" mass="0.015" diaginertia="2e-6 2e-6 1e-6"/>
                        <joint name="finger_joint2" class="finger"/>
                        <geom class="finger_pad" type="box" size="0.01 0.008 0.027"
                              pos="0 0.008 0.027"/>
                      </body>
                    </body>
                  </body>
                </body>
              </body>
            </body>
          </body>
        </body>
      </body>
    </body>
)";

constexpr const char* kHeader = R"(<mujoco model="muvla_tabletop">
  <compiler angle="radian" autolimits="true"/>
  <option timestep="0.01" gravity="0 0 -9.81"/>
  <size njmax="1000" nconmax="400"/>
  <statistic extent="1" center="0 0 0.2"/>
  <visual>
    <global offwidth="128" offheight="128"/>
    <quality offsamples="4" shadowsize="0" numslices="16" numstacks="8"/>
    <map znear="0.01" zfar="100"/>
    <headlight ambient="0.25 0.25 0.25" diffuse="0.3 0.3 0.3" specular="0.05 0.05 0.05"/>
  </visual>
  <default>
    <geom friction="0.3 0.005 0.0001" condim="3" density="1000" solref="0.01 1"/>
    <default class="arm">
      <joint type="hinge" axis="0 0 1" damping="100" armature="0.1"/>
    </default>
    <default class="finger">
      <joint type="slide" axis="0 1 0" range="0 0.04" damping="100" armature="0.5"/>
    </default>
    <default class="visual_arm">
      <geom contype="0" conaffinity="0" rgba="0.92 0.92 0.95 1" mass="0"/>
    </default>
    <default class="wrist_arm">
      <geom contype="2" conaffinity="1" rgba="0.92 0.92 0.95 1" mass="0"/>
    </default>
    <default class="finger_pad">
      <geom contype="2" conaffinity="1" rgba="0.25 0.25 0.27 1" friction="2 0.005 0.0001"
            mass="0"/>
    </default>
    <default class="object">
      <geom contype="1" conaffinity="3"/>
    </default>
  </default>
  <asset>
    <material name="table" rgba="0.62 0.47 0.33 1" specular="0.1" shininess="0.1"/>
    <material name="ground" rgba="0.3 0.3 0.32 1"/>
  </asset>
  <worldbody>
    <light name="top" directional="true" pos="0 0 2" dir="0 0 -1" diffuse="0.45 0.45 0.45"
           specular="0.1 0.1 0.1" castshadow="false"/>
    <light name="side" directional="true" pos="1 1 1.5" dir="-0.5 -0.5 -1"
           diffuse="0.2 0.2 0.2" specular="0 0 0" castshadow="false"/>
    <geom name="ground" type="plane" size="4 4 1" pos="0 0 -0.9196" material="ground"
          contype="1" conaffinity="3"/>
    <geom name="table" type="box" size="0.6045 1.209 0.4598" pos="-0.12 0 -0.4598"
          material="table" contype="0" conaffinity="0"/>
    <geom name="table_top" type="plane" size="0.6045 1.209 0.01" pos="-0.12 0 0" group="4"
          contype="1" conaffinity="3"/>
    <camera name="base" pos="0.3 0 0.6" xyaxes="0 1 0 -0.781 0 0.625" fovy="90"/>
)";

// Joint drives (ManiSkill panda.py: stiffness 1000, damping 100, force limit 100). The damping
// is MuJoCo joint damping (integrated implicitly by the Euler integrator, so the light wrist
// joints stay stable at 100 Hz); the stiffness term comes from a motor whose command is
// computed every substep by StepWithDrives() (panda.h) so that the *total* drive force
// 1000 (target - q) - 100 q̇ is limited to ±100, as in a PhysX drive.
constexpr const char* kActuators = R"(  <actuator>
    <motor name="a1" joint="joint1" gear="1"/>
    <motor name="a2" joint="joint2" gear="1"/>
    <motor name="a3" joint="joint3" gear="1"/>
    <motor name="a4" joint="joint4" gear="1"/>
    <motor name="a5" joint="joint5" gear="1"/>
    <motor name="a6" joint="joint6" gear="1"/>
    <motor name="a7" joint="joint7" gear="1"/>
    <motor name="f1" joint="finger_joint1" gear="1"/>
    <motor name="f2" joint="finger_joint2" gear="1"/>
  </actuator>
  <contact>
    <exclude body1="left_finger" body2="right_finger"/>
  </contact>
)";

std::string Num(double v) { return fmt::format("{:.6g}", v); }

std::string GeomXml(const GeomSpec& g, std::string rgba) {
  if (g.rgb[0] >= 0) {
    rgba = fmt::format("{} {} {} 1", Num(g.rgb[0]), Num(g.rgb[1]), Num(g.rgb[2]));
  }
  std::string s = fmt::format(R"(<geom class="object" type="{}" size="{} {} {}" rgba="{}")",
                              g.type, Num(g.size[0]), Num(g.size[1]), Num(g.size[2]), rgba);
  if (g.group >= 0) s += fmt::format(R"( group="{}")", g.group);
  if (g.visual_only) s += R"( contype="0" conaffinity="0")";
  if (g.friction >= 0) s += fmt::format(R"( friction="{} 0.005 0.0001")", Num(g.friction));
  if (g.use_fromto) {
    s += fmt::format(R"( fromto="{} {} {} {} {} {}")", Num(g.fromto[0]), Num(g.fromto[1]),
                     Num(g.fromto[2]), Num(g.fromto[3]), Num(g.fromto[4]), Num(g.fromto[5]));
  } else {
    s += fmt::format(R"( pos="{} {} {}" quat="{} {} {} {}")", Num(g.pos[0]), Num(g.pos[1]),
                     Num(g.pos[2]), Num(g.quat[0]), Num(g.quat[1]), Num(g.quat[2]),
                     Num(g.quat[3]));
  }
  return s + "/>";
}

std::once_flag g_handlers_once;

void ThrowingError(const char* msg) { throw core::Error(std::string("MuJoCo error: ") + msg); }
void LoggingWarning(const char* msg) { LOG_WRN("MuJoCo warning: {}", msg); }

}  // namespace

std::array<double, 3> ParkingPosition(int k) { return {double(k), 0.0, 1000.0}; }

bool IsParked(const std::array<double, 3>& pos) { return pos[2] > 100.0; }

bool BodyRendered(const mjModel* m, int body) {
  for (int g = 0; g < m->ngeom; ++g)
    if (m->geom_bodyid[g] == body && m->geom_group[g] != 3) return true;
  return false;
}

std::string BuildTabletopXml(const std::vector<SceneObject>& objects) {
  std::string xml = kHeader;
  xml += kPandaXml;
  for (size_t k = 0; k < objects.size(); ++k) {
    const SceneObject& o = objects[k];
    const auto park = ParkingPosition(int(k));
    const std::string rgba = fmt::format("{} {} {} 1", Num(o.rgb[0]), Num(o.rgb[1]), Num(o.rgb[2]));
    if (o.mocap) {
      xml += fmt::format("    <body name=\"obj{}\" mocap=\"true\" pos=\"{} {} {}\">\n", k,
                         Num(park[0]), Num(park[1]), Num(park[2]));
    } else {
      xml += fmt::format(
          "    <body name=\"obj{}\" pos=\"{} {} {}\">\n      <freejoint name=\"obj{}_free\"/>\n", k,
          Num(park[0]), Num(park[1]), Num(park[2]), k);
    }
    for (const GeomSpec& g : o.geoms) xml += "      " + GeomXml(g, rgba) + "\n";
    xml += "    </body>\n";
  }
  xml += "  </worldbody>\n";
  xml += kActuators;
  xml += "</mujoco>\n";
  return xml;
}

SharedModel CompileModel(const std::string& xml) {
  InstallMujocoHandlers();
  static std::mutex mutex;
  static std::map<std::string, SharedModel> cache;
  std::lock_guard<std::mutex> lock(mutex);
  auto it = cache.find(xml);
  if (it != cache.end()) return it->second;

  // mj_loadXML reads files only: go through a virtual file system held in memory.
  auto vfs_holder = std::make_unique<mjVFS>();  // ~2 MB: never on the stack
  mjVFS& vfs = *vfs_holder;
  mj_defaultVFS(&vfs);
  const std::string name = "muvla_tabletop.xml";
  MUVLA_CHECK(mj_makeEmptyFileVFS(&vfs, name.c_str(), int(xml.size())) == 0,
              "CompileModel: VFS allocation failed");
  const int idx = mj_findFileVFS(&vfs, name.c_str());
  std::copy(xml.begin(), xml.end(), static_cast<char*>(vfs.filedata[idx]));
  char error[1024] = {0};
  mjModel* m = mj_loadXML(name.c_str(), &vfs, error, sizeof(error));
  mj_deleteVFS(&vfs);
  MUVLA_CHECK(m != nullptr, "CompileModel: MuJoCo rejected the scene: {}", error);
  SharedModel model(m, MjModelDeleter());
  cache.emplace(xml, model);
  return model;
}

void InstallMujocoHandlers() {
  std::call_once(g_handlers_once, [] {
    mju_user_error = &ThrowingError;
    if (mju_user_warning == nullptr) mju_user_warning = &LoggingWarning;
  });
}

}  // namespace muvla::sim
