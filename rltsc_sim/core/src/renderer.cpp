#include "rltsc_sim/renderer.h"

#ifdef RLTSC_SIM_WITH_EGL
#include <EGL/egl.h>
#include <EGL/eglext.h>
#else
#include <GL/osmesa.h>
#endif

#include <algorithm>
#include <cstring>
#include <stdexcept>
#include <vector>

namespace rltsc_sim {

RenderBackend parse_render_backend(const std::string& name) {
  if (name == "osmesa") return RenderBackend::kOsmesa;
  if (name == "egl") return RenderBackend::kEgl;
  throw std::invalid_argument("unknown render backend '" + name + "' (expected osmesa or egl)");
}

std::string to_string(RenderBackend backend) { return backend == RenderBackend::kEgl ? "egl" : "osmesa"; }

RenderBackend built_render_backend() {
#ifdef RLTSC_SIM_WITH_EGL
  return RenderBackend::kEgl;
#else
  return RenderBackend::kOsmesa;
#endif
}

// A GL context that can be made current on the calling thread. MuJoCo
// renders into its own offscreen framebuffer, so the default framebuffer
// here only has to exist.
class Renderer::GlContext {
 public:
  virtual ~GlContext() = default;
  virtual void make_current() = 0;
};

namespace {

#ifndef RLTSC_SIM_WITH_EGL
class OsmesaContext : public Renderer::GlContext {
 public:
  OsmesaContext() : buffer_(kSize * kSize * 4) {
    context_ = OSMesaCreateContextExt(OSMESA_RGBA, 24, 8, 0, nullptr);
    if (!context_) throw std::runtime_error("OSMesa: cannot create a context");
    make_current();
  }
  ~OsmesaContext() override { OSMesaDestroyContext(context_); }
  void make_current() override {
    if (OSMesaGetCurrentContext() == context_) return;
    if (!OSMesaMakeCurrent(context_, buffer_.data(), GL_UNSIGNED_BYTE, kSize, kSize)) {
      throw std::runtime_error("OSMesa: cannot make the context current");
    }
  }

 private:
  static constexpr int kSize = 16;
  OSMesaContext context_;
  std::vector<unsigned char> buffer_;
};
#else
class EglContext : public Renderer::GlContext {
 public:
  EglContext() {
    display_ = open_display();
    const EGLint config_attributes[] = {EGL_RED_SIZE,
                                        8,
                                        EGL_GREEN_SIZE,
                                        8,
                                        EGL_BLUE_SIZE,
                                        8,
                                        EGL_ALPHA_SIZE,
                                        8,
                                        EGL_DEPTH_SIZE,
                                        24,
                                        EGL_STENCIL_SIZE,
                                        8,
                                        EGL_RENDERABLE_TYPE,
                                        EGL_OPENGL_BIT,
                                        EGL_SURFACE_TYPE,
                                        EGL_PBUFFER_BIT,
                                        EGL_NONE};
    EGLConfig config;
    EGLint count = 0;
    if (!eglChooseConfig(display_, config_attributes, &config, 1, &count) || count < 1) {
      throw std::runtime_error("EGL: no RGBA8/depth24 OpenGL config");
    }
    eglBindAPI(EGL_OPENGL_API);
    context_ = eglCreateContext(display_, config, EGL_NO_CONTEXT, nullptr);
    if (context_ == EGL_NO_CONTEXT) throw std::runtime_error("EGL: cannot create a context");
    make_current();
  }
  // Headless machines have no default display: fall back to the first EGL
  // device (NVIDIA's headless path; Mesa also answers with EGL_PLATFORM=surfaceless).
  static EGLDisplay open_display() {
    EGLDisplay display = eglGetDisplay(EGL_DEFAULT_DISPLAY);
    if (display != EGL_NO_DISPLAY && eglInitialize(display, nullptr, nullptr)) return display;
    auto query_devices = reinterpret_cast<PFNEGLQUERYDEVICESEXTPROC>(eglGetProcAddress("eglQueryDevicesEXT"));
    auto platform_display =
        reinterpret_cast<PFNEGLGETPLATFORMDISPLAYEXTPROC>(eglGetProcAddress("eglGetPlatformDisplayEXT"));
    EGLDeviceEXT devices[8];
    EGLint count = 0;
    if (query_devices && platform_display && query_devices(8, devices, &count)) {
      for (EGLint i = 0; i < count; ++i) {
        display = platform_display(EGL_PLATFORM_DEVICE_EXT, devices[i], nullptr);
        if (display != EGL_NO_DISPLAY && eglInitialize(display, nullptr, nullptr)) return display;
      }
    }
    throw std::runtime_error("EGL: neither the default display nor any EGL device initialises");
  }

  ~EglContext() override {
    eglMakeCurrent(display_, EGL_NO_SURFACE, EGL_NO_SURFACE, EGL_NO_CONTEXT);
    eglDestroyContext(display_, context_);
    // No eglTerminate: the display is shared by every context in the process.
  }
  void make_current() override {
    if (eglGetCurrentContext() == context_) return;
    if (!eglMakeCurrent(display_, EGL_NO_SURFACE, EGL_NO_SURFACE, context_)) {
      throw std::runtime_error("EGL: cannot make the context current (surfaceless)");
    }
  }

 private:
  EGLDisplay display_;
  EGLContext context_;
};
#endif

std::unique_ptr<Renderer::GlContext> make_gl_context(RenderBackend backend) {
  if (backend != built_render_backend()) {
    throw std::invalid_argument("render backend '" + to_string(backend) +
                                "' is not in this build, which renders with '" +
                                to_string(built_render_backend()) +
                                "' (reconfigure with -DRLTSC_SIM_RENDER=" + to_string(backend) + ")");
  }
#ifdef RLTSC_SIM_WITH_EGL
  return std::make_unique<EglContext>();
#else
  return std::make_unique<OsmesaContext>();
#endif
}

}  // namespace

Renderer::Renderer(mjModel* model, int width, int height, RenderBackend backend)
    : model_(model), backend_(backend), gl_(make_gl_context(backend)) {
  mjv_defaultScene(&scene_);
  mjv_defaultOption(&option_);
  mjv_defaultCamera(&camera_);
  mjr_defaultContext(&context_);
  mjv_makeScene(model_, &scene_, 2000);
  make_context(width, height);
}

Renderer::~Renderer() {
  gl_->make_current();
  mjr_freeContext(&context_);
  mjv_freeScene(&scene_);
}

void Renderer::make_context(int width, int height) {
  gl_->make_current();
  if (context_made_) mjr_freeContext(&context_);
  model_->vis.global.offwidth = std::max(model_->vis.global.offwidth, width);
  model_->vis.global.offheight = std::max(model_->vis.global.offheight, height);
  mjr_makeContext(model_, &context_, mjFONTSCALE_100);
  context_made_ = true;
  mjr_setBuffer(mjFB_OFFSCREEN, &context_);
  if (context_.currentBuffer != mjFB_OFFSCREEN) {
    throw std::runtime_error("MuJoCo: offscreen framebuffer not available in this GL context");
  }
}

void Renderer::upload_texture(int texture_id) {
  if (texture_id < 0 || texture_id >= model_->ntex)
    throw std::invalid_argument("texture id " + std::to_string(texture_id) + " out of range");
  gl_->make_current();
  mjr_uploadTexture(model_, &context_, texture_id);
}

Image Renderer::render(mjData* data, int camera_id, int width, int height) {
  if (camera_id < -1 || camera_id >= model_->ncam) {
    throw std::invalid_argument("camera id " + std::to_string(camera_id) + " out of range (model has " +
                                std::to_string(model_->ncam) + " cameras)");
  }
  if (width <= 0 || height <= 0) throw std::invalid_argument("image size must be positive");
  gl_->make_current();
  if (width > context_.offWidth || height > context_.offHeight) make_context(width, height);
  mjr_setBuffer(mjFB_OFFSCREEN, &context_);

  camera_.type = camera_id >= 0 ? mjCAMERA_FIXED : mjCAMERA_FREE;
  camera_.fixedcamid = camera_id;
  mjv_updateScene(model_, data, &option_, nullptr, &camera_, mjCAT_ALL, &scene_);
  if (tendons_as_boxes_) {
    for (int i = 0; i < scene_.ngeom; ++i) {
      mjvGeom& geom = scene_.geoms[i];
      if (geom.objtype != mjOBJ_TENDON || geom.type != mjGEOM_CAPSULE) continue;
      // A square section of half-side w shows 2w..2.8w across as it turns,
      // the capsule 2r: w = 0.9 r draws the string on ~91% of the capsule's
      // pixels and adds ~14% (test_rendering), where w = r adds ~20%.
      geom.type = mjGEOM_BOX;
      geom.size[0] = geom.size[1] = 0.9f * geom.size[0];
    }
  }
  const mjrRect viewport = {0, 0, width, height};
  mjr_render(viewport, &scene_, &context_);

  Image image;
  image.width = width;
  image.height = height;
  image.rgb.resize(static_cast<size_t>(width) * height * 3);
  std::vector<unsigned char> bottom_first(image.rgb.size());
  mjr_readPixels(bottom_first.data(), nullptr, viewport, &context_);
  const size_t row = static_cast<size_t>(width) * 3;
  for (int y = 0; y < height; ++y) {
    std::memcpy(&image.rgb[y * row], &bottom_first[(height - 1 - y) * row], row);
  }
  return image;
}

}  // namespace rltsc_sim
