#include "rltsc_sim/physics.h"

#include <cmath>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <stdexcept>
#include <system_error>

#include "rltsc_sim/quote_input.h"

namespace rltsc_sim {

namespace {

// MuJoCo compiles a geom of any size, but its collision search slows
// without bound as sizes grow (fuzz_mjcf: a cylinder 1e88 m long held one
// reset past 20 s in libccd). No scene of these tasks is near 1 km across.
constexpr double kMaxExtentMetres = 1e3;

// The first geom or body placed or sized beyond kMaxExtentMetres (or not
// finite), as an error message; empty when there is none.
std::string oversized_part(const mjModel* m) {
  auto beyond = [](const mjtNum* values, int count) {
    for (int k = 0; k < count; ++k) {
      if (!(std::abs(values[k]) <= kMaxExtentMetres)) return values[k];
    }
    return mjtNum{0};
  };
  auto describe = [&](mjtObj type, int id, const char* kind, const char* what, mjtNum value) {
    const char* name = mj_id2name(m, type, id);
    std::ostringstream text;
    text << kind << " " << (name ? "'" + std::string(name) + "'" : "#" + std::to_string(id)) << " has a "
         << what << " of " << value << " m (at most " << kMaxExtentMetres << " m)";
    return text.str();
  };
  for (int g = 0; g < m->ngeom; ++g) {
    if (const mjtNum v = beyond(m->geom_size + 3 * g, 3)) return describe(mjOBJ_GEOM, g, "geom", "size", v);
    if (const mjtNum v = beyond(m->geom_pos + 3 * g, 3))
      return describe(mjOBJ_GEOM, g, "geom", "position", v);
    if (const mjtNum v = beyond(m->geom_rbound + g, 1))
      return describe(mjOBJ_GEOM, g, "geom", "bounding radius", v);
  }
  for (int b = 0; b < m->nbody; ++b) {
    if (const mjtNum v = beyond(m->body_pos + 3 * b, 3))
      return describe(mjOBJ_BODY, b, "body", "position", v);
  }
  return "";
}

}  // namespace

Physics::Physics(const std::string& mjcf_path) : path_(mjcf_path) {
  // MuJoCo calls a file it cannot open an "XML parse error": name the real cause.
  std::error_code error_code;  // the throwing overload would echo a megabyte path in its message
  if (!std::filesystem::exists(mjcf_path, error_code)) {
    throw std::runtime_error("MJCF file " + quote_input(mjcf_path) + " does not exist" +
                             (error_code ? " (" + error_code.message() + ")" : ""));
  }
  // A device or fifo (/dev/zero) would be read forever.
  if (!std::filesystem::is_regular_file(mjcf_path, error_code))
    throw std::runtime_error("MJCF file " + quote_input(mjcf_path) + " is not a regular file");
  constexpr std::uintmax_t kMaxMjcfBytes = 64u << 20;
  if (std::filesystem::file_size(mjcf_path, error_code) > kMaxMjcfBytes)
    throw std::runtime_error("MJCF file " + quote_input(mjcf_path) + " is over 64 MiB");
  if (!std::ifstream(mjcf_path))
    throw std::runtime_error("MJCF file " + quote_input(mjcf_path) + " cannot be read");
  char error[1000] = "";
  // A compiled model (.mjb, what a remote load_task sends) or MJCF/URDF.
  const bool compiled = mjcf_path.size() > 4 && mjcf_path.compare(mjcf_path.size() - 4, 4, ".mjb") == 0;
  model_ = compiled ? mj_loadModel(mjcf_path.c_str(), nullptr)
                    : mj_loadXML(mjcf_path.c_str(), nullptr, error, sizeof(error));
  if (!model_) {
    throw std::runtime_error("cannot load " + std::string(compiled ? "compiled model" : "MJCF") + " '" +
                             mjcf_path +
                             "': " + (compiled ? "not a model of this MuJoCo version, or corrupt" : error));
  }
  if (const std::string oversized = oversized_part(model_); !oversized.empty()) {
    mj_deleteModel(model_);
    throw std::runtime_error("MJCF '" + mjcf_path + "': " + oversized);
  }
  data_ = mj_makeData(model_);
  if (!data_) {
    mj_deleteModel(model_);
    throw std::runtime_error("cannot allocate mjData for '" + mjcf_path + "'");
  }
  mj_forward(model_, data_);
}

Physics::~Physics() {
  mj_deleteData(data_);
  mj_deleteModel(model_);
}

int Physics::named_id(mjtObj type, const std::string& name, const char* kind) const {
  const int id = mj_name2id(model_, type, name.c_str());
  if (id < 0) {
    throw std::out_of_range(std::string("model '") + path_ + "' has no " + kind + " named '" + name + "'");
  }
  return id;
}

int Physics::joint_id(const std::string& name) const { return named_id(mjOBJ_JOINT, name, "joint"); }
int Physics::body_id(const std::string& name) const { return named_id(mjOBJ_BODY, name, "body"); }
int Physics::site_id(const std::string& name) const { return named_id(mjOBJ_SITE, name, "site"); }
int Physics::sensor_id(const std::string& name) const { return named_id(mjOBJ_SENSOR, name, "sensor"); }
int Physics::geom_id(const std::string& name) const { return named_id(mjOBJ_GEOM, name, "geom"); }
int Physics::camera_id(const std::string& name) const { return named_id(mjOBJ_CAMERA, name, "camera"); }

double Physics::joint_position(int joint) const { return data_->qpos[model_->jnt_qposadr[joint]]; }
double Physics::joint_velocity(int joint) const { return data_->qvel[model_->jnt_dofadr[joint]]; }
void Physics::set_joint_position(int joint, double value) { data_->qpos[model_->jnt_qposadr[joint]] = value; }

void Physics::step(int substeps) {
  for (int i = 0; i < substeps; ++i) mj_step(model_, data_);
  mj_step1(model_, data_);
}

void Physics::forward_without_actuation() {
  const int flags = model_->opt.disableflags;
  model_->opt.disableflags |= mjDSBL_ACTUATION;
  mj_forward(model_, data_);
  model_->opt.disableflags = flags;
}

void Physics::reset_data() { mj_resetData(model_, data_); }

}  // namespace rltsc_sim
