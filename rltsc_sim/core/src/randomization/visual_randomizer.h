#pragma once

// Draws an episode's look into a model's visual fields (colours, textures,
// lights, cameras) and adds image noise. Internal to the core library.

#include <mujoco/mujoco.h>

#include <cstdint>
#include <vector>

#include "rltsc_sim/image.h"
#include "rltsc_sim/randomization.h"

namespace rltsc_sim {

class VisualRandomizer {
 public:
  /// Resolves the colour groups (std::invalid_argument naming a group that
  /// names no geom), reduces the textures it recolours to at most
  /// texture_side and builds the texture pool. Construct before the
  /// renderer uploads the model's textures.
  VisualRandomizer(mjModel* model, const VisualRandomization& config, std::uint64_t pool_seed);

  /// Puts back the defaults, then draws world's look. Returns the textures
  /// whose pixels changed since the last call (to upload).
  std::vector<int> apply(std::uint64_t world);
  /// Puts back the defaults; returns the textures to upload.
  std::vector<int> apply_defaults();
  /// Adds the level's pixel noise to frame `frame` of world `world`.
  void add_image_noise(Image& image, std::uint64_t world, std::int64_t frame) const;

  double pool_build_seconds() const { return pool_seconds_; }
  int pool_size() const;

 private:
  struct Group {
    std::vector<int> materials, geoms, textures;
    bool distinct = false;
  };
  struct TextureBase {
    int id = -1;
    int faces = 1;                                    // 6 for a cube stored face by face
    std::vector<std::uint8_t> pixels;                 // the (reduced) default texture, rgb
    double lum_low = 0, lum_high = 1;                 // luminance range of the default
    std::vector<std::vector<std::uint8_t>> patterns;  // pool: masks, one byte per pixel
    bool uploaded_default = true;
  };
  // A colour change: c -> lerp(c, low + (high - low) * normalised luminance, weight) + shift.
  struct Recolor {
    double low[3] = {0, 0, 0}, high[3] = {0, 0, 0}, shift[3] = {0, 0, 0};
    double weight = 0;
  };

  void resolve_groups();
  void reduce_texture(TextureBase& texture);
  void build_patterns(TextureBase& texture, std::uint64_t seed);
  Recolor draw_recolor(std::uint64_t seed) const;
  void recolor_group(const Group& group, const Recolor& recolor, std::vector<int>& changed);
  void draw_textures(std::uint64_t world, std::vector<int>& changed);
  void draw_camera(std::uint64_t world);
  void draw_lights(std::uint64_t world);
  void restore_defaults();
  TextureBase* texture_base(int id);

  mjModel* model_;
  VisualRandomization config_;
  std::vector<Group> groups_;
  std::vector<TextureBase> textures_;
  // Defaults of every field a draw writes.
  std::vector<float> mat_rgba_, geom_rgba_, light_ambient_, light_diffuse_, light_specular_;
  std::vector<mjtNum> cam_pos_, cam_quat_, cam_pos0_, cam_poscom0_, cam_mat0_, cam_fovy_;
  std::vector<mjtNum> light_dir_, light_dir0_;
  std::vector<mjtByte> light_active_;
  float headlight_ambient_[3], headlight_diffuse_[3], headlight_specular_[3];
  std::vector<int> dirty_textures_;  // textures holding a drawn variant, not their default
  double pool_seconds_ = 0;
};

}  // namespace rltsc_sim
