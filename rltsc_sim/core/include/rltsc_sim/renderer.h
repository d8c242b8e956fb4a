#pragma once

#include <mujoco/mujoco.h>

#include <memory>
#include <string>

#include "rltsc_sim/image.h"

namespace rltsc_sim {

/// Which OpenGL implementation renders offscreen.
enum class RenderBackend {
  kOsmesa,  ///< Mesa's software rasteriser; works everywhere.
  kEgl,     ///< GPU through EGL (surfaceless); builds with RLTSC_SIM_RENDER=egl.
};

/// Parses "osmesa" / "egl"; throws std::invalid_argument otherwise.
RenderBackend parse_render_backend(const std::string& name);
std::string to_string(RenderBackend backend);
/// The backend this build renders with (chosen at configure time by
/// RLTSC_SIM_RENDER; one per build because MuJoCo's GL loader cannot tell
/// libOSMesa and libEGL apart in one process).
RenderBackend built_render_backend();

/// Renders MuJoCo cameras into memory.
///
/// Owns one GL context, MuJoCo's render context and a scene. Each render()
/// makes the context current on the calling thread, so a Renderer may move
/// between threads but must be used by one thread at a time; separate
/// Renderers (one per Environment) can render on separate threads.
class Renderer {
 public:
  /// `model` must outlive the renderer. Its offscreen buffer size is raised
  /// to at least width x height (which is why it is not const).
  Renderer(mjModel* model, int width, int height, RenderBackend backend);
  ~Renderer();
  Renderer(const Renderer&) = delete;
  Renderer& operator=(const Renderer&) = delete;

  /// Renders camera `camera_id` (>= 0: a model camera; -1: the free camera)
  /// at the given size. Sizes above the current buffer rebuild the context.
  /// Throws std::invalid_argument on a bad camera id or size.
  Image render(mjData* data, int camera_id, int width, int height);

  RenderBackend backend() const { return backend_; }

  /// Sends texture `texture_id` of the model to the GL context again, after
  /// its pixels in mjModel::tex_rgb changed (domain randomisation).
  void upload_texture(int texture_id);

  /// Whether tendon segments are drawn as thin boxes (the default) rather
  /// than MuJoCo's capsules. MuJoCo 2.2 draws a slack limited tendon
  /// (ball_in_cup's string) as a hanging curve of many capsules, each a
  /// tessellated mesh: on llvmpipe ~3/4 of that task's frame. At the tasks'
  /// sizes the string is under a pixel wide, and thin boxes draw it on the
  /// same pixels but a few (test_rendering), at a quarter of the cost.
  void set_tendons_as_boxes(bool boxes) { tendons_as_boxes_ = boxes; }

  /// A backend's GL context (defined in renderer.cpp).
  class GlContext;

 private:
  void make_context(int width, int height);

  mjModel* model_;
  RenderBackend backend_;
  std::unique_ptr<GlContext> gl_;
  mjvScene scene_;
  mjvOption option_;
  mjvCamera camera_;
  mjrContext context_;
  bool context_made_ = false;
  bool tendons_as_boxes_ = true;
};

}  // namespace rltsc_sim
