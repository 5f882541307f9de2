# muvla_sim: Task interface, registry, procedural tasks, and the MuJoCo world + tasks.
# GL platform: OSMesa only (one platform per process, formats-and-platform §9.1).
find_library(MUVLA_OSMESA_LIBRARY OSMesa REQUIRED)
find_path(MUVLA_OSMESA_INCLUDE_DIR GL/osmesa.h REQUIRED)
set(MUVLA_SIM_SOURCES
  registry.cc
  tasks/delayed_cue/delayed_cue.cc
  gl_context.cc
  renderer.cc
  scene.cc
  task_util.cc
  panda.cc
  tasks/common/shapes.cc
  tasks/common/cue_recall.cc
  tasks/remember_color/remember_color.cc
  tasks/remember_shape/remember_shape.cc
  tasks/remember_shape_and_color/remember_shape_and_color.cc
  tasks/common/tabletop_task.cc
  tasks/shell_game/shell_game.cc
  tasks/intercept/intercept.cc
  tasks/rotate/rotate.cc
  tasks/take_it_back/take_it_back.cc
  tasks/common/libero_task.cc
  tasks/libero_spatial/libero_spatial.cc
  tasks/libero_object/libero_object.cc
  tasks/libero_goal/libero_goal.cc
  tasks/libero_long/libero_long.cc
)
muvla_add_library(sim SOURCES ${MUVLA_SIM_SOURCES} DEPS muvla::core muvla_mujoco)
target_link_libraries(muvla_sim PUBLIC ${MUVLA_OSMESA_LIBRARY})
target_include_directories(muvla_sim SYSTEM PRIVATE ${MUVLA_OSMESA_INCLUDE_DIR})
