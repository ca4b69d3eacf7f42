// Task facts and the compiled models against the documented geometry.
#include "tasks/task.hpp"

#include <gtest/gtest.h>

#include <fstream>
#include <sstream>

namespace hipode::tasks {
namespace {

std::string read_file(const std::string& path) {
  std::ifstream in(path);
  std::stringstream text;
  text << in.rdbuf();
  return text.str();
}

int geom_id(const mjModel* m, const char* name) {
  const int id = mj_name2id(m, mjOBJ_GEOM, name);
  EXPECT_GE(id, 0) << name;
  return id;
}

TEST(TaskTest, EmbeddedModelsAreTheCheckedInFiles) {
  for (TaskId id : all_task_ids()) {
    const TaskFacts& facts = task_facts(id);
    EXPECT_EQ(std::string(embedded_model_xml(facts.model_file)),
              read_file(std::string(HIPODE_TASK_MODELS_DIR) + "/" + facts.model_file))
        << facts.model_file;
  }
}

TEST(TaskTest, DimensionsMatchGym) {
  struct Expected { TaskId id; int obs, act, nq, nv, frame_skip; double dt; };
  for (const Expected& e : {Expected{TaskId::kHopper, 11, 3, 6, 6, 4, 0.008},
                            Expected{TaskId::kHalfCheetah, 17, 6, 9, 9, 5, 0.05},
                            Expected{TaskId::kWalker2d, 17, 6, 9, 9, 4, 0.008}}) {
    auto task = Task::make(e.id);
    SCOPED_TRACE(task->name());
    EXPECT_EQ(task->observation_dim(), e.obs);
    EXPECT_EQ(task->action_dim(), e.act);
    EXPECT_EQ(task->nq(), e.nq);
    EXPECT_EQ(task->nv(), e.nv);
    EXPECT_EQ(task->facts().frame_skip, e.frame_skip);
    EXPECT_DOUBLE_EQ(task->dt(), e.dt);
    EXPECT_EQ(task->facts().max_episode_steps, 1000);
    for (int i = 0; i < task->action_dim(); ++i) {
      EXPECT_EQ(task->ctrl_low(i), -1.0);
      EXPECT_EQ(task->ctrl_high(i), 1.0);
    }
  }
}

TEST(TaskTest, ParsesGymAndD4rlNames) {
  EXPECT_EQ(parse_task_id("hopper"), TaskId::kHopper);
  EXPECT_EQ(parse_task_id("Hopper-v4"), TaskId::kHopper);
  EXPECT_EQ(parse_task_id("HalfCheetah-v4"), TaskId::kHalfCheetah);
  EXPECT_EQ(parse_task_id("half_cheetah"), TaskId::kHalfCheetah);
  EXPECT_EQ(parse_task_id("Walker2d-v4"), TaskId::kWalker2d);
  EXPECT_THROW(parse_task_id("ant"), std::invalid_argument);
}

TEST(TaskTest, HopperGeometryIsTheDocumentedOne) {
  auto task = Task::make(TaskId::kHopper);
  const mjModel* m = task->model();
  EXPECT_EQ(m->opt.integrator, mjINT_RK4);
  EXPECT_DOUBLE_EQ(m->opt.timestep, 0.002);
  mjData* d = mj_makeData(m);
  mj_forward(m, d);
  auto expect_capsule = [&](const char* name, double radius, double half_length, double x, double z) {
    const int g = geom_id(m, name);
    EXPECT_NEAR(m->geom_size[3 * g], radius, 1e-12) << name;
    EXPECT_NEAR(m->geom_size[3 * g + 1], half_length, 1e-12) << name;
    EXPECT_NEAR(d->geom_xpos[3 * g], x, 1e-12) << name;
    EXPECT_NEAR(d->geom_xpos[3 * g + 2], z, 1e-12) << name;
  };
  expect_capsule("torso_geom", 0.05, 0.2, 0.0, 1.25);   // z 1.05..1.45
  expect_capsule("thigh_geom", 0.05, 0.225, 0.0, 0.825);  // z 0.6..1.05
  expect_capsule("leg_geom", 0.04, 0.25, 0.0, 0.35);     // z 0.1..0.6
  expect_capsule("foot_geom", 0.06, 0.195, 0.065, 0.1);  // x -0.13..0.26
  EXPECT_DOUBLE_EQ(m->geom_friction[3 * geom_id(m, "foot_geom")], 2.0);
  EXPECT_DOUBLE_EQ(m->geom_friction[3 * geom_id(m, "leg_geom")], 0.9);
  EXPECT_DOUBLE_EQ(m->geom_friction[3 * geom_id(m, "floor")], 1.0);  // MuJoCo default, as in Gym
  // Root joints free of limits, armature and damping; the others armature 1, damping 1.
  for (int j = 0; j < m->njnt; ++j) {
    const int dof = m->jnt_dofadr[j];
    const bool root = j < 3;
    EXPECT_EQ(m->jnt_limited[j] != 0, !root) << j;
    EXPECT_DOUBLE_EQ(m->dof_armature[dof], root ? 0.0 : 1.0) << j;
    EXPECT_DOUBLE_EQ(m->dof_damping[dof], root ? 0.0 : 1.0) << j;
  }
  EXPECT_NEAR(m->jnt_range[2 * 3], -150.0 * M_PI / 180.0, 1e-12);
  EXPECT_NEAR(m->jnt_range[2 * 5 + 1], 45.0 * M_PI / 180.0, 1e-12);
  for (int a = 0; a < m->nu; ++a) EXPECT_DOUBLE_EQ(m->actuator_gear[6 * a], 200.0);
  // qpos[1] is the torso height (rootz ref 1.25).
  EXPECT_DOUBLE_EQ(m->qpos0[1], 1.25);
  mj_deleteData(d);
}

TEST(TaskTest, HalfCheetahGearsAndRanges) {
  auto task = Task::make(TaskId::kHalfCheetah);
  const mjModel* m = task->model();
  EXPECT_DOUBLE_EQ(m->opt.timestep, 0.01);
  const double gears[] = {120, 90, 60, 120, 60, 30};
  const double ranges[][2] = {{-0.52, 1.05}, {-0.785, 0.785}, {-0.4, 0.785},
                              {-1.0, 0.7},   {-1.2, 0.87},    {-0.5, 0.5}};
  for (int a = 0; a < 6; ++a) {
    EXPECT_DOUBLE_EQ(m->actuator_gear[6 * a], gears[a]) << a;
    const int joint = m->actuator_trnid[2 * a];
    EXPECT_DOUBLE_EQ(m->jnt_range[2 * joint], ranges[a][0]) << a;
    EXPECT_DOUBLE_EQ(m->jnt_range[2 * joint + 1], ranges[a][1]) << a;
  }
  double mass = 0;
  for (int b = 0; b < m->nbody; ++b) mass += m->body_mass[b];
  EXPECT_NEAR(mass, 14.0, 1e-9);
}

TEST(TaskTest, Walker2dLegsAreHopperLegs) {
  auto walker = Task::make(TaskId::kWalker2d);
  const mjModel* m = walker->model();
  for (int a = 0; a < m->nu; ++a) EXPECT_DOUBLE_EQ(m->actuator_gear[6 * a], 100.0);
  for (int j = 3; j < m->njnt; ++j) {
    const bool foot = (j == 5 || j == 8);
    EXPECT_NEAR(m->jnt_range[2 * j], (foot ? -45.0 : -150.0) * M_PI / 180.0, 1e-12) << j;
    EXPECT_NEAR(m->jnt_range[2 * j + 1], (foot ? 45.0 : 0.0) * M_PI / 180.0, 1e-12) << j;
  }
}

TEST(TaskTest, ModelThatDoesNotFitTheFactsIsRejected) {
  TaskFacts facts = task_facts(TaskId::kWalker2d);
  EXPECT_THROW(Task::from_xml(facts, embedded_model_xml("hopper.xml")), std::runtime_error);
  EXPECT_THROW(Task::from_xml(facts, "<mujoco><worldbody><body></mujoco>"), std::runtime_error);
}

}  // namespace
}  // namespace hipode::tasks
