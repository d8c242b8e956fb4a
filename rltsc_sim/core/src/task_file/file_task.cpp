#include "task_file/file_task.h"

#include <cmath>
#include <functional>
#include <sstream>

#include "rltsc_sim/quote_input.h"
#include "rltsc_sim/tolerance.h"

namespace rltsc_sim::task_file {
namespace {

using Scalar = std::function<double(const Physics&)>;

/// A compiled scalar and how the file wrote it (for `rltsc_task check`).
struct Term {
  Scalar value;
  std::string text;
};

std::string number_text(double value) {
  std::ostringstream out;
  out << value;
  return out.str();
}

std::string join(const std::vector<std::string>& names) {
  std::string out;
  for (const std::string& name : names) out += (out.empty() ? "" : ", ") + name;
  return out;
}

// ---- names in the model ----

int count_of(const mjModel* m, mjtObj type) {
  switch (type) {
    case mjOBJ_JOINT:
      return m->njnt;
    case mjOBJ_BODY:
      return m->nbody;
    case mjOBJ_SITE:
      return m->nsite;
    case mjOBJ_GEOM:
      return m->ngeom;
    case mjOBJ_SENSOR:
      return m->nsensor;
    case mjOBJ_CAMERA:
      return m->ncam;
    case mjOBJ_ACTUATOR:
      return m->nu;
    default:
      return 0;
  }
}

std::vector<std::string> names_of(const mjModel* m, mjtObj type) {
  std::vector<std::string> names;
  for (int id = 0; id < count_of(m, type); ++id) {
    const char* name = mj_id2name(m, type, id);
    if (name && *name) names.push_back(name);
  }
  return names;
}

}  // namespace

int find_named(const At& at, const Physics& physics, mjtObj type, const char* kind, const std::string& name) {
  const int id = mj_name2id(physics.model(), type, name.c_str());
  if (id < 0) {
    at.fail("the model has no " + std::string(kind) + " named " + quote_input(name) +
            " (nearest: " + nearest_names(name, names_of(physics.model(), type)) + ")");
  }
  return id;
}

namespace {

// ---- points: bodies, sites and geoms, each with a position and a frame ----

struct Point {
  enum Kind { kBody, kSite, kGeom } kind;
  int id;
  std::string text;
};

Point find_point(const At& at, const Physics& physics) {
  const std::string text = at.text();
  const struct {
    const char* prefix;
    Point::Kind kind;
    mjtObj type;
  } kinds[] = {{"body", Point::kBody, mjOBJ_BODY},
               {"site", Point::kSite, mjOBJ_SITE},
               {"geom", Point::kGeom, mjOBJ_GEOM}};
  const auto slash = text.find('/');
  if (slash != std::string::npos) {
    const std::string prefix = text.substr(0, slash), name = text.substr(slash + 1);
    for (const auto& k : kinds) {
      if (prefix == k.prefix) return {k.kind, find_named(at, physics, k.type, k.prefix, name), text};
    }
    at.fail(quote_input(text) + ": write body/NAME, site/NAME or geom/NAME");
  }
  // A bare name is fine while one kind has it.
  std::vector<Point> found;
  std::vector<std::string> all;
  for (const auto& k : kinds) {
    const int id = mj_name2id(physics.model(), k.type, text.c_str());
    if (id >= 0) found.push_back({k.kind, id, std::string(k.prefix) + "/" + text});
    for (const std::string& name : names_of(physics.model(), k.type))
      all.push_back(std::string(k.prefix) + "/" + name);
  }
  if (found.size() == 1) return found[0];
  if (found.empty())
    at.fail("the model has no body, site or geom named " + quote_input(text) +
            " (nearest: " + nearest_names(text, all) + ")");
  at.fail(quote_input(text) + " names more than one kind of element; write body/" + text + ", site/" + text +
          " or geom/" + text);
}

const double* position_of(const Physics& physics, const Point& p) {
  const mjData* d = physics.data();
  switch (p.kind) {
    case Point::kBody:
      return d->xpos + 3 * p.id;
    case Point::kSite:
      return d->site_xpos + 3 * p.id;
    case Point::kGeom:
      return d->geom_xpos + 3 * p.id;
  }
  return nullptr;
}

const double* orientation_of(const Physics& physics, const Point& p) {
  const mjData* d = physics.data();
  switch (p.kind) {
    case Point::kBody:
      return d->xmat + 9 * p.id;
    case Point::kSite:
      return d->site_xmat + 9 * p.id;
    case Point::kGeom:
      return d->geom_xmat + 9 * p.id;
  }
  return nullptr;
}

std::vector<int> read_axes(const At& at) {
  const std::string text = at.text();
  std::vector<int> axes;
  for (char c : text) {
    const int axis = c == 'x' ? 0 : c == 'y' ? 1 : c == 'z' ? 2 : -1;
    if (axis < 0) at.fail(quote_input(text) + " is not a set of axes (x, y, z: xy, xyz, z)");
    for (int seen : axes) {
      if (seen == axis) at.fail(quote_input(text) + " names an axis twice");
    }
    axes.push_back(axis);
  }
  return axes;
}

/// A world vector's coordinates in `frame` (its orientation's transpose
/// applied), or in the world frame when there is none.
struct Frame {
  bool world = true;
  Point point{Point::kBody, 0, "world"};
  double coordinate(const Physics& physics, const double* world_vector, int axis) const {
    if (world) return world_vector[axis];
    const double* r = orientation_of(physics, point);
    return r[axis] * world_vector[0] + r[3 + axis] * world_vector[1] + r[6 + axis] * world_vector[2];
  }
};

Frame read_frame(const At& at, const Physics& physics) {
  Frame frame;
  if (at.has("frame")) {
    frame.world = false;
    frame.point = find_point(at["frame"], physics);
  }
  return frame;
}

std::string points_text(const std::vector<Point>& points) {
  std::string out;
  for (const Point& point : points) out += (out.empty() ? "" : ", ") + point.text;
  return out;
}

std::string entries_text(const std::vector<int>& entries) {
  static const char* const names[] = {"xx", "xy", "xz", "yx", "yy", "yz", "zx", "zy", "zz"};
  std::string out;
  for (int e : entries) out += (out.empty() ? "" : ", ") + std::string(names[e]);
  return out;
}

// ---- joints ----

std::vector<int> read_joints(const At& at, const Physics& physics) {
  std::vector<int> joints;
  for (const std::string& name : at.texts())
    joints.push_back(find_named(at, physics, mjOBJ_JOINT, "joint", name));
  return joints;
}

int single_dof_joint(const At& at, const Physics& physics, const std::string& name) {
  const int joint = find_named(at, physics, mjOBJ_JOINT, "joint", name);
  const int type = physics.model()->jnt_type[joint];
  if (type != mjJNT_HINGE && type != mjJNT_SLIDE)
    at.fail("joint " + quote_input(name) +
            " is a ball or free joint; only hinge and slide joints have one position");
  return joint;
}

int qpos_width(int type) { return type == mjJNT_FREE ? 7 : type == mjJNT_BALL ? 4 : 1; }
int dof_width(int type) { return type == mjJNT_FREE ? 6 : type == mjJNT_BALL ? 3 : 1; }

// ---- scalar quantities and reward expressions ----

Sigmoid read_sigmoid(const At& at) {
  const std::string name = at.text();
  const std::pair<const char*, Sigmoid> sigmoids[] = {
      {"gaussian", Sigmoid::kGaussian},   {"hyperbolic", Sigmoid::kHyperbolic},
      {"long_tail", Sigmoid::kLongTail},  {"reciprocal", Sigmoid::kReciprocal},
      {"cosine", Sigmoid::kCosine},       {"linear", Sigmoid::kLinear},
      {"quadratic", Sigmoid::kQuadratic}, {"tanh_squared", Sigmoid::kTanhSquared}};
  std::vector<std::string> names;
  for (const auto& [text, sigmoid] : sigmoids) {
    if (name == text) return sigmoid;
    names.push_back(text);
  }
  at.fail("unknown sigmoid " + quote_input(name) + " (nearest: " + nearest_names(name, names) + ")");
}

Term read_expression(const At& at, const Physics& physics);

Term read_quantity(const At& at, const std::string& kind, const Physics& physics) {
  const At value = at[kind.c_str()];
  if (kind == "joint_position" || kind == "joint_velocity") {
    at.only_keys({kind.c_str()});
    const int joint = single_dof_joint(value, physics, value.text());
    if (kind == "joint_position")
      return {[joint](const Physics& p) { return p.joint_position(joint); },
              "joint_position(" + value.text() + ")"};
    return {[joint](const Physics& p) { return p.joint_velocity(joint); },
            "joint_velocity(" + value.text() + ")"};
  }
  if (kind == "distance") {
    at.only_keys({"distance"});
    value.only_keys({"from", "to", "axes"});
    const Point from = find_point(value["from"], physics), to = find_point(value["to"], physics);
    const std::vector<int> axes = value.has("axes") ? read_axes(value["axes"]) : std::vector<int>{0, 1, 2};
    const std::string text = "distance(" + from.text + ", " + to.text +
                             (value.has("axes") ? ", " + value["axes"].text() : "") + ")";
    return {[from, to, axes](const Physics& p) {
              const double* a = position_of(p, from);
              const double* b = position_of(p, to);
              double d[3];
              for (std::size_t i = 0; i < axes.size(); ++i) d[i] = b[axes[i]] - a[axes[i]];
              if (axes.size() == 1) return std::abs(d[0]);
              if (axes.size() == 2) return std::hypot(d[0], d[1]);
              return std::hypot(d[0], d[1], d[2]);
            },
            text};
  }
  if (kind == "height") {
    at.only_keys({"height"});
    const Point point = find_point(value, physics);
    return {[point](const Physics& p) { return position_of(p, point)[2]; }, "height(" + point.text + ")"};
  }
  if (kind == "coordinate") {
    at.only_keys({"coordinate"});
    value.only_keys({"of", "axis", "frame"});
    const Point point = find_point(value["of"], physics);
    const std::vector<int> axis = read_axes(value["axis"]);
    if (axis.size() != 1) value["axis"].fail("must be one axis: x, y or z");
    const Frame frame = read_frame(value, physics);
    return {[point, axis, frame](const Physics& p) {
              double v[3];
              const double* x = position_of(p, point);
              const double* o = frame.world ? nullptr : position_of(p, frame.point);
              for (int i = 0; i < 3; ++i) v[i] = x[i] - (o ? o[i] : 0.0);
              return frame.coordinate(p, v, axis[0]);
            },
            "coordinate(" + point.text + ", " + value["axis"].text() + ", frame " + frame.point.text + ")"};
  }
  if (kind == "upright") {
    at.only_keys({"upright"});
    const Point point = find_point(value, physics);
    // zz of the orientation: the cosine between the element's z axis and the world's.
    return {[point](const Physics& p) { return orientation_of(p, point)[8]; }, "upright(" + point.text + ")"};
  }
  if (kind == "sensor") {
    at.only_keys({"sensor"});
    const std::string name = value.is_map() ? value["name"].text() : value.text();
    if (value.is_map()) value.only_keys({"name", "index"});
    const int sensor = find_named(value, physics, mjOBJ_SENSOR, "sensor", name);
    const int dim = physics.model()->sensor_dim[sensor];
    const int index = value.has("index") ? value["index"].integer(0, dim - 1) : 0;
    if (!value.has("index") && dim != 1)
      value.fail("sensor " + quote_input(name) + " has " + std::to_string(dim) +
                 " values; write {name: " + name + ", index: K}");
    const int address = physics.model()->sensor_adr[sensor] + index;
    return {[address](const Physics& p) { return p.data()->sensordata[address]; },
            "sensor(" + name + (dim > 1 ? "[" + std::to_string(index) + "]" : "") + ")"};
  }
  if (kind == "control") {
    at.only_keys({"control"});
    const int actuator = find_named(value, physics, mjOBJ_ACTUATOR, "actuator", value.text());
    return {[actuator](const Physics& p) { return p.data()->ctrl[actuator]; },
            "control(" + value.text() + ")"};
  }
  // control_norm
  at.only_keys({"control_norm"});
  std::vector<int> actuators;
  if (value.is_text() && value.text() == "all") {
    for (int a = 0; a < physics.model()->nu; ++a) actuators.push_back(a);
  } else {
    for (const std::string& name : value.texts())
      actuators.push_back(find_named(value, physics, mjOBJ_ACTUATOR, "actuator", name));
  }
  return {[actuators](const Physics& p) {
            double sum = 0;
            for (int a : actuators) sum += p.data()->ctrl[a] * p.data()->ctrl[a];
            return std::sqrt(sum);
          },
          "control_norm(" +
              (value.is_text() ? value.text() : std::to_string(actuators.size()) + " actuators") + ")"};
}

Term read_tolerance(const At& at, const Physics& physics) {
  at.only_keys({"of", "bounds", "margin", "sigmoid", "value_at_margin"});
  const Term of = read_expression(at["of"], physics);
  const std::vector<double> bounds = at["bounds"].numbers(2, true);
  if (bounds[0] > bounds[1])
    at["bounds"].fail("low " + number_text(bounds[0]) + " is above high " + number_text(bounds[1]));
  const double margin = at.has("margin") ? at["margin"].number() : 0.0;
  if (margin < 0) at["margin"].fail("must be >= 0");
  const Sigmoid sigmoid = at.has("sigmoid") ? read_sigmoid(at["sigmoid"]) : Sigmoid::kGaussian;
  const double value_at_margin = at.has("value_at_margin") ? at["value_at_margin"].number() : 0.1;
  try {
    sigmoid_value(1.0, sigmoid, value_at_margin);
  } catch (const std::invalid_argument&) {
    (at.has("value_at_margin") ? at["value_at_margin"] : at)
        .fail("value_at_margin " + number_text(value_at_margin) +
              " is outside what this sigmoid admits ((0, 1); [0, 1) for "
              "cosine, linear and quadratic)");
  }
  const Scalar x = of.value;
  return {[x, bounds, margin, sigmoid, value_at_margin](const Physics& p) {
            return tolerance(x(p), bounds[0], bounds[1], margin, sigmoid, value_at_margin);
          },
          "tolerance(" + of.text + ", bounds [" + number_text(bounds[0]) + ", " + number_text(bounds[1]) +
              "], margin " + number_text(margin) + (at.has("sigmoid") ? ", " + at["sigmoid"].text() : "") +
              (at.has("value_at_margin") ? ", value_at_margin " + number_text(value_at_margin) : "") + ")"};
}

std::vector<Term> read_terms(const At& list, const Physics& physics) {
  if (list.size() == 0) list.fail("must not be empty");
  std::vector<Term> terms;
  for (std::size_t i = 0; i < list.size(); ++i) terms.push_back(read_expression(list.item(i), physics));
  return terms;
}

Term read_expression(const At& at, const Physics& physics) {
  if (at.is_text()) {
    const double constant = at.number();
    return {[constant](const Physics&) { return constant; }, number_text(constant)};
  }
  const std::string kind =
      at.which({"tolerance", "product", "sum", "affine", "joint_position", "joint_velocity", "distance",
                "height", "coordinate", "upright", "sensor", "control", "control_norm"});
  if (kind == "tolerance") {
    at.only_keys({"tolerance"});
    return read_tolerance(at["tolerance"], physics);
  }
  if (kind == "product") {
    at.only_keys({"product"});
    const std::vector<Term> terms = read_terms(at["product"], physics);
    std::string text = "product(";
    std::vector<Scalar> factors;
    for (const Term& t : terms) {
      text += (factors.empty() ? "" : ", ") + t.text;
      factors.push_back(t.value);
    }
    return {[factors](const Physics& p) {
              double value = factors[0](p);
              for (std::size_t i = 1; i < factors.size(); ++i) value *= factors[i](p);
              return value;
            },
            text + ")"};
  }
  if (kind == "sum") {
    at.only_keys({"sum", "weights"});
    const std::vector<Term> terms = read_terms(at["sum"], physics);
    std::vector<double> weights(terms.size(), 1.0);
    if (at.has("weights")) {
      weights = at["weights"].numbers(terms.size());
    }
    std::string text = "sum(";
    std::vector<Scalar> parts;
    for (std::size_t i = 0; i < terms.size(); ++i) {
      text += (i ? ", " : "") + number_text(weights[i]) + " * " + terms[i].text;
      parts.push_back(terms[i].value);
    }
    return {[parts, weights](const Physics& p) {
              double value = 0;
              for (std::size_t i = 0; i < parts.size(); ++i) value += weights[i] * parts[i](p);
              return value;
            },
            text + ")"};
  }
  if (kind == "affine") {
    at.only_keys({"affine"});
    const At affine = at["affine"];
    affine.only_keys({"of", "scale", "offset"});
    const Term of = read_expression(affine["of"], physics);
    const double scale = affine.has("scale") ? affine["scale"].number() : 1.0;
    const double offset = affine.has("offset") ? affine["offset"].number() : 0.0;
    const Scalar x = of.value;
    return {[x, scale, offset](const Physics& p) { return scale * x(p) + offset; },
            number_text(scale) + " * " + of.text + " + " + number_text(offset)};
  }
  return read_quantity(at, kind, physics);
}

// ---- observation terms ----

struct ObservationTerm {
  std::function<void(const Physics&, std::vector<double>&)> append;
  std::string text;
};

ObservationTerm read_observation_term(const At& at, const Physics& physics) {
  const mjModel* m = physics.model();
  const std::string kind = at.which({"joint_positions", "joint_velocities", "positions", "offset",
                                     "orientations", "heights", "sensors", "controls", "quantity"});
  at.only_keys({kind.c_str()});
  const At value = at[kind.c_str()];
  const bool all = value.is_text() && value.text() == "all";
  if (kind == "joint_positions" || kind == "joint_velocities") {
    const bool positions = kind == "joint_positions";
    std::vector<int> addresses;
    if (all) {
      for (int i = 0; i < (positions ? m->nq : m->nv); ++i) addresses.push_back(i);
    } else {
      for (int joint : read_joints(value, physics)) {
        const int start = positions ? m->jnt_qposadr[joint] : m->jnt_dofadr[joint];
        const int width = positions ? qpos_width(m->jnt_type[joint]) : dof_width(m->jnt_type[joint]);
        for (int k = 0; k < width; ++k) addresses.push_back(start + k);
      }
    }
    return {[addresses, positions](const Physics& p, std::vector<double>& out) {
              const double* source = positions ? p.data()->qpos : p.data()->qvel;
              for (int a : addresses) out.push_back(source[a]);
            },
            kind + ": " + (all ? "all" : join(value.texts()))};
  }
  if (kind == "positions" || kind == "offset") {
    const bool offset = kind == "offset";
    if (offset) {
      value.only_keys({"from", "to", "frame", "axes"});
    } else {
      value.only_keys({"of", "frame", "axes"});
    }
    std::vector<Point> points;
    if (offset) {
      points = {find_point(value["from"], physics), find_point(value["to"], physics)};
    } else {
      for (const At& entry : value["of"].entries()) points.push_back(find_point(entry, physics));
    }
    const Frame frame = read_frame(value, physics);
    const std::vector<int> axes = value.has("axes") ? read_axes(value["axes"]) : std::vector<int>{0, 1, 2};
    std::string text = kind + ": ";
    for (const Point& point : points) text += point.text + " ";
    text += "in " + frame.point.text + " axes " + (value.has("axes") ? value["axes"].text() : "xyz");
    return {
        [points, frame, axes, offset](const Physics& p, std::vector<double>& out) {
          auto emit = [&](const double* world_vector) {
            for (int axis : axes) out.push_back(frame.coordinate(p, world_vector, axis));
          };
          if (offset) {
            const double* a = position_of(p, points[0]);
            const double* b = position_of(p, points[1]);
            const double v[3] = {b[0] - a[0], b[1] - a[1], b[2] - a[2]};
            emit(v);
            return;
          }
          const double* o = frame.world ? nullptr : position_of(p, frame.point);
          for (const Point& point : points) {
            const double* x = position_of(p, point);
            const double v[3] = {x[0] - (o ? o[0] : 0.0), x[1] - (o ? o[1] : 0.0), x[2] - (o ? o[2] : 0.0)};
            emit(v);
          }
        },
        text};
  }
  if (kind == "orientations") {
    value.only_keys({"of", "entries"});
    std::vector<Point> points;
    for (const At& entry : value["of"].entries()) points.push_back(find_point(entry, physics));
    std::vector<int> entries = {0, 1, 2, 3, 4, 5, 6, 7, 8};
    if (value.has("entries")) {
      entries.clear();
      const char* names[] = {"xx", "xy", "xz", "yx", "yy", "yz", "zx", "zy", "zz"};
      const std::vector<std::string> all_names(std::begin(names), std::end(names));
      const At list = value["entries"];
      for (const std::string& entry : list.texts()) {
        int index = -1;
        for (int k = 0; k < 9; ++k) {
          if (entry == names[k]) index = k;
        }
        if (index < 0)
          list.fail("unknown orientation entry " + quote_input(entry) +
                    " (nearest: " + nearest_names(entry, all_names) + ")");
        entries.push_back(index);
      }
    }
    return {[points, entries](const Physics& p, std::vector<double>& out) {
              for (const Point& point : points) {
                const double* r = orientation_of(p, point);
                for (int e : entries) out.push_back(r[e]);
              }
            },
            "orientations: " + points_text(points) + "; entries " + entries_text(entries)};
  }
  if (kind == "heights") {
    std::vector<Point> points;
    for (const At& entry : value.entries()) points.push_back(find_point(entry, physics));
    return {[points](const Physics& p, std::vector<double>& out) {
              for (const Point& point : points) out.push_back(position_of(p, point)[2]);
            },
            "heights: " + points_text(points)};
  }
  if (kind == "sensors" || kind == "controls") {
    const bool sensors = kind == "sensors";
    std::vector<int> addresses;
    if (all) {
      for (int i = 0; i < (sensors ? m->nsensordata : m->nu); ++i) addresses.push_back(i);
    } else {
      for (const std::string& name : value.texts()) {
        const int id = find_named(value, physics, sensors ? mjOBJ_SENSOR : mjOBJ_ACTUATOR,
                                  sensors ? "sensor" : "actuator", name);
        const int start = sensors ? m->sensor_adr[id] : id;
        const int width = sensors ? m->sensor_dim[id] : 1;
        for (int k = 0; k < width; ++k) addresses.push_back(start + k);
      }
    }
    return {[addresses, sensors](const Physics& p, std::vector<double>& out) {
              const double* source = sensors ? p.data()->sensordata : p.data()->ctrl;
              for (int a : addresses) out.push_back(source[a]);
            },
            kind + ": " + std::to_string(addresses.size()) + " values"};
  }
  const Term quantity = read_expression(value, physics);
  const Scalar x = quantity.value;
  return {[x](const Physics& p, std::vector<double>& out) { out.push_back(x(p)); },
          "quantity: " + quantity.text};
}

// ---- resets ----

using ResetStep = std::function<void(Physics&, Random&)>;

/// A draw: uniform in [low, high], normal(mean, std) or a fixed value.
struct Draw {
  enum Kind { kUniform, kNormal, kValue } kind = kValue;
  double a = 0, b = 0;
  double operator()(Random& random) const {
    switch (kind) {
      case kUniform:
        return random.uniform(a, b);
      case kNormal:
        return a + b * random.normal();
      case kValue:
        return a;
    }
    return a;
  }
  std::string text() const {
    if (kind == kUniform) return "uniform[" + number_text(a) + ", " + number_text(b) + "]";
    if (kind == kNormal) return "normal(mean " + number_text(a) + ", std " + number_text(b) + ")";
    return "= " + number_text(a);
  }
};

/// The draw of a reset entry; `range` (uniform over a limited joint's
/// range) is resolved by the caller, per joint.
Draw read_draw(const At& at, const char* kind_key, bool* over_range) {
  const std::string kind = at.which({"uniform", "normal", "value"});
  at.only_keys({kind_key, kind.c_str()});
  const At value = at[kind.c_str()];
  Draw draw;
  if (kind == "uniform") {
    draw.kind = Draw::kUniform;
    if (value.is_text() && value.text() == "range") {
      if (!over_range) value.fail("'range' is for joint positions only; give [low, high]");
      *over_range = true;
      return draw;
    }
    const std::vector<double> bounds = value.numbers(2);
    if (bounds[0] > bounds[1])
      value.fail("low " + number_text(bounds[0]) + " is above high " + number_text(bounds[1]));
    draw.a = bounds[0];
    draw.b = bounds[1];
  } else if (kind == "normal") {
    draw.kind = Draw::kNormal;
    value.only_keys({"mean", "std"});
    draw.a = value.has("mean") ? value["mean"].number() : 0.0;
    draw.b = value["std"].number();
    if (draw.b < 0) value["std"].fail("must be >= 0");
  } else {
    draw.a = value.number();
  }
  if (over_range) *over_range = false;
  return draw;
}

ResetStep read_joint_reset(const At& at, bool positions, const Physics& physics, std::string& text) {
  const char* key = positions ? "joint_position" : "joint_velocity";
  const mjModel* m = physics.model();
  bool over_range = false;
  const Draw draw = read_draw(at, key, positions ? &over_range : nullptr);
  const At target = at[key];
  std::vector<int> addresses;  // into qpos or qvel, in draw order
  std::vector<Draw> draws;
  if (!positions && target.is_text() && target.text() == "all") {
    for (int i = 0; i < m->nv; ++i) addresses.push_back(i);
    draws.assign(addresses.size(), draw);
    text = "joint_velocity all (" + std::to_string(m->nv) + " dofs) ~ " + draw.text();
  } else {
    text = std::string(key) + " ";
    for (const std::string& name : target.texts()) {
      const int joint = positions ? single_dof_joint(target, physics, name)
                                  : find_named(target, physics, mjOBJ_JOINT, "joint", name);
      Draw own = draw;
      if (over_range) {
        if (!m->jnt_limited[joint])
          target.fail("joint " + quote_input(name) +
                      " has no range (it is not limited); give uniform: [low, high]");
        own.a = m->jnt_range[2 * joint];
        own.b = m->jnt_range[2 * joint + 1];
      }
      const int start = positions ? m->jnt_qposadr[joint] : m->jnt_dofadr[joint];
      const int width = positions ? 1 : dof_width(m->jnt_type[joint]);
      for (int k = 0; k < width; ++k) {
        addresses.push_back(start + k);
        draws.push_back(own);
      }
      text += name + " ~ " + own.text() + "; ";
    }
  }
  return [addresses, draws, positions](Physics& p, Random& random) {
    double* target = positions ? p.data()->qpos : p.data()->qvel;
    for (std::size_t i = 0; i < addresses.size(); ++i) target[addresses[i]] = draws[i](random);
  };
}

std::pair<double, double> read_interval(const At& at) {
  const std::vector<double> v = at.numbers(2);
  if (v[0] > v[1]) at.fail("low " + number_text(v[0]) + " is above high " + number_text(v[1]));
  return {v[0], v[1]};
}

ResetStep read_place(const At& at, const Physics& physics, std::string& text) {
  const mjModel* m = physics.model();
  const std::string shape = at.which({"box", "polar", "spherical"});
  at.only_keys({"place", shape.c_str()});
  const At name_at = at["place"];
  const std::string name = name_at.text();
  const int body = find_named(name_at, physics, mjOBJ_BODY, "body", name);
  // Where the body's position lives in mjData: mocap_pos, or a free joint's qpos.
  int mocap = m->body_mocapid[body], free_qpos = -1;
  if (mocap < 0) {
    for (int j = 0; j < m->njnt; ++j) {
      if (m->jnt_bodyid[j] == body && m->jnt_type[j] == mjJNT_FREE) free_qpos = m->jnt_qposadr[j];
    }
    if (free_qpos < 0)
      name_at.fail("body " + quote_input(name) +
                   " is neither a mocap body nor on a free joint, so it cannot be placed");
  }
  auto position = [mocap, free_qpos](Physics& p) {
    return mocap >= 0 ? p.data()->mocap_pos + 3 * mocap : p.data()->qpos + free_qpos;
  };
  const At spec = at[shape.c_str()];
  if (shape == "box") {
    spec.only_keys({"low", "high"});
    const std::vector<double> low = spec["low"].numbers(3), high = spec["high"].numbers(3);
    for (int i = 0; i < 3; ++i) {
      if (low[i] > high[i])
        spec.fail("low[" + std::to_string(i) + "] is above high[" + std::to_string(i) + "]");
    }
    text = "place " + name + " in a box (x, then y, then z uniform)";
    return [position, low, high](Physics& p, Random& random) {
      double* x = position(p);
      for (int i = 0; i < 3; ++i) x[i] = random.uniform(low[i], high[i]);
    };
  }
  if (shape == "polar") {
    // angle first, then radius; axes [u, v] get r cos(angle), r sin(angle).
    spec.only_keys({"angle", "radius", "axes", "center"});
    const auto angle = read_interval(spec["angle"]);
    const auto radius = read_interval(spec["radius"]);
    std::vector<int> axes = {0, 1};
    if (spec.has("axes")) {
      axes.clear();
      for (const At& axis : spec["axes"].entries()) {
        const std::vector<int> one = read_axes(axis);
        if (one.size() != 1) spec["axes"].fail("each axis is one of x, y, z");
        axes.push_back(one[0]);
      }
      if (axes.size() != 2 || axes[0] == axes[1])
        spec["axes"].fail("must be two different axes, e.g. [x, y]");
    }
    const std::vector<double> center =
        spec.has("center") ? spec["center"].numbers(2) : std::vector<double>{0, 0};
    text = "place " + name + " in polar coordinates (angle uniform[" + number_text(angle.first) + ", " +
           number_text(angle.second) + "], then radius uniform[" + number_text(radius.first) + ", " +
           number_text(radius.second) + "])";
    return [position, angle, radius, axes, center](Physics& p, Random& random) {
      const double a = random.uniform(angle.first, angle.second);
      const double r = random.uniform(radius.first, radius.second);
      double* x = position(p);
      x[axes[0]] = center[0] + r * std::cos(a);
      x[axes[1]] = center[1] + r * std::sin(a);
    };
  }
  // spherical: azimuth, then elevation, then radius, around a center.
  spec.only_keys({"azimuth", "elevation", "radius", "center"});
  const auto azimuth = read_interval(spec["azimuth"]);
  const auto elevation = read_interval(spec["elevation"]);
  const auto radius = read_interval(spec["radius"]);
  const std::vector<double> center =
      spec.has("center") ? spec["center"].numbers(3) : std::vector<double>{0, 0, 0};
  text = "place " + name + " in spherical coordinates (azimuth, elevation, radius uniform)";
  return [position, azimuth, elevation, radius, center](Physics& p, Random& random) {
    const double az = random.uniform(azimuth.first, azimuth.second);
    const double el = random.uniform(elevation.first, elevation.second);
    const double r = random.uniform(radius.first, radius.second);
    double* x = position(p);
    x[0] = center[0] + r * std::cos(el) * std::cos(az);
    x[1] = center[1] + r * std::cos(el) * std::sin(az);
    x[2] = center[2] + r * std::sin(el);
  };
}

// ---- the task ----

class FileTask : public Task {
 public:
  void initialize_episode(Physics& physics, Random& random) const override {
    for (const ResetStep& step : reset_) step(physics, random);
    if (settle_ > 0) {
      mjModel* m = physics.model();
      mjData* d = physics.data();
      const int flags = m->opt.disableflags;
      m->opt.disableflags |= mjDSBL_ACTUATION;
      for (int i = 0; i < settle_; ++i) mj_step(m, d);
      m->opt.disableflags = flags;
      d->time = 0;  // the episode starts once the scene has settled
    }
  }
  double reward(const Physics& physics) const override { return reward_(physics); }
  std::vector<double> state_observation(const Physics& physics) const override {
    std::vector<double> out;
    for (const ObservationTerm& term : observation_) term.append(physics, out);
    return out;
  }
  bool terminated(const Physics& physics) const override {
    for (const auto& condition : termination_) {
      if (condition(physics)) return true;
    }
    return false;
  }
  ActionMap action_map(const Physics&) const override { return action_map_; }

  std::vector<ObservationTerm> observation_;
  Scalar reward_;
  std::vector<std::function<bool(const Physics&)>> termination_;
  std::vector<ResetStep> reset_;
  int settle_ = 0;
  ActionMap action_map_;
};

std::function<bool(const Physics&)> read_condition(const At& at, const Physics& physics, std::string& text) {
  const std::string kind = at.which({"below", "above", "outside"});
  at.only_keys({"of", kind.c_str()});
  const Term of = read_expression(at["of"], physics);
  const Scalar x = of.value;
  if (kind == "outside") {
    const auto bounds = read_interval(at["outside"]);
    text = of.text + " outside [" + number_text(bounds.first) + ", " + number_text(bounds.second) + "]";
    return [x, bounds](const Physics& p) {
      const double v = x(p);
      return v < bounds.first || v > bounds.second;
    };
  }
  const double limit = at[kind.c_str()].number();
  text = of.text + " " + kind + " " + number_text(limit);
  if (kind == "below") return [x, limit](const Physics& p) { return x(p) < limit; };
  return [x, limit](const Physics& p) { return x(p) > limit; };
}

Task::ActionMap read_actuators(const At& root, const Physics& physics, std::string& text) {
  const mjModel* m = physics.model();
  Task::ActionMap map;
  auto add = [&](int actuator, const At* range_at) {
    const bool limited = m->actuator_ctrllimited[actuator];
    auto [low, high] = Task::ctrl_range(m, actuator);
    if (range_at) {
      const auto range = read_interval(*range_at);
      if (range.first == range.second) range_at->fail("an empty range leaves the action no effect");
      if (limited && (range.first < low || range.second > high))
        range_at->fail("range leaves the actuator's ctrlrange [" + number_text(low) + ", " +
                       number_text(high) + "]");
      low = range.first;
      high = range.second;
    }
    for (int seen : map.actuators) {
      if (seen == actuator)
        root["actuators"].fail("names actuator '" + std::string(mj_id2name(m, mjOBJ_ACTUATOR, actuator)) +
                               "' twice");
    }
    map.add(actuator, low, high);
    const char* name = mj_id2name(m, mjOBJ_ACTUATOR, actuator);
    text += "  " + std::to_string(map.actuators.size() - 1) + ": " +
            (name ? name : "#" + std::to_string(actuator)) + " ctrl in [" + number_text(low) + ", " +
            number_text(high) + "]\n";
  };
  if (!root.has("actuators") || (root["actuators"].is_text() && root["actuators"].text() == "all")) {
    for (int a = 0; a < m->nu; ++a) add(a, nullptr);
  } else {
    const At list = root["actuators"];
    for (std::size_t i = 0; i < list.size(); ++i) {
      const At entry = list.item(i);
      if (entry.is_map()) {
        entry.only_keys({"name", "range"});
        const At range = entry.has("range") ? entry["range"] : entry;
        add(find_named(entry["name"], physics, mjOBJ_ACTUATOR, "actuator", entry["name"].text()),
            entry.has("range") ? &range : nullptr);
      } else {
        add(find_named(entry, physics, mjOBJ_ACTUATOR, "actuator", entry.text()), nullptr);
      }
    }
  }
  if (map.actuators.empty()) root.fail("the model has no actuators, so there is nothing to act with");
  return map;
}

}  // namespace

std::unique_ptr<Task> build_file_task(const At& root, const Physics& physics, std::string* summary) {
  auto task = std::make_unique<FileTask>();
  std::ostringstream text;

  const At observation = root["observation"];
  if (observation.size() == 0) observation.fail("the state observation is empty; list at least one term");
  std::vector<double> scratch;
  text << "observation:\n";
  for (std::size_t i = 0; i < observation.size(); ++i) {
    ObservationTerm term = read_observation_term(observation.item(i), physics);
    const std::size_t begin = scratch.size();
    term.append(physics, scratch);
    text << "  [" << begin << ", " << scratch.size() << ") " << term.text << "\n";
    task->observation_.push_back(std::move(term));
  }
  const Term reward = read_expression(root["reward"], physics);
  task->reward_ = reward.value;
  text << "reward: " << reward.text << "\n";

  text << "termination:";
  if (root.has("termination")) {
    const At termination = root["termination"];
    std::vector<At> conditions;
    if (termination.is_list()) {
      for (std::size_t i = 0; i < termination.size(); ++i) conditions.push_back(termination.item(i));
    } else {
      conditions.push_back(termination);
    }
    for (const At& condition : conditions) {
      std::string condition_text;
      task->termination_.push_back(read_condition(condition, physics, condition_text));
      text << "\n  when " << condition_text << " (discount 0)";
    }
    text << "\n";
  } else {
    text << " none (every episode runs to its time limit, discount 1)\n";
  }

  text << "reset (draws in this order):\n";
  if (root.has("reset")) {
    const At reset = root["reset"];
    for (std::size_t i = 0; i < reset.size(); ++i) {
      const At entry = reset.item(i);
      const std::string kind = entry.which({"joint_position", "joint_velocity", "place"});
      std::string step_text;
      if (kind == "place") {
        task->reset_.push_back(read_place(entry, physics, step_text));
      } else {
        task->reset_.push_back(read_joint_reset(entry, kind == "joint_position", physics, step_text));
      }
      text << "  " << i + 1 << ". " << step_text << "\n";
    }
  }
  if (root.has("settle")) {
    task->settle_ = root["settle"].integer(0, 100000);
    text << "  then settle " << task->settle_ << " physics steps without actuation\n";
  }
  std::string actions_text;
  task->action_map_ = read_actuators(root, physics, actions_text);
  text << "actions (" << task->action_map_.actuators.size() << ", each in [-1, 1]):\n" << actions_text;
  if (summary) *summary = text.str();
  return task;
}

}  // namespace rltsc_sim::task_file
