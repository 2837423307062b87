// SPDX-License-Identifier: AGPL-3.0-or-later
// The simulated camera's response: transmitted light -> electrons (with shot
// and read noise) -> analogue gain and saturation -> the ISP's colour gains,
// brightness, black and white levels, gamma and saturation -> 8-bit RGB.
// Everything the camera settings name is honoured here.

#include <algorithm>
#include <cmath>
#include <vector>

#include "optics.h"
#include "wood3d/sim/random.h"

namespace wood3d::sim {
namespace {

// Noise samples come from a fixed table of 2^20 standard normal values, read
// sequentially from a random offset for every row and channel: one load per
// sample instead of a generator step and a transform, which is most of what
// a 1280x1024 section would otherwise cost. The table itself is drawn once
// from sim::Rng (seed fixed), so it is the same on every machine; 1 M values
// read from 3000 random offsets a section leave no pattern a pipeline could
// lock onto.
class NormalTable {
 public:
  static constexpr std::size_t kSize = std::size_t{1} << 20;
  static const NormalTable& instance() {
    static const NormalTable table;
    return table;
  }
  // `count` consecutive samples; valid for count <= kSlack.
  const float* at(std::uint64_t random) const { return values_.data() + (random & (kSize - 1)); }
  static constexpr std::size_t kSlack = 16384;

 private:
  NormalTable() : values_(kSize + kSlack) {
    Rng rng(0x4E4F524D414Cull);  // "NORMAL"
    for (float& v : values_) v = static_cast<float>(rng.normal());
  }
  std::vector<float> values_;
};

std::vector<float> falloff(int n, double centre, double half_diagonal, double k) {
  std::vector<float> v(static_cast<std::size_t>(n));
  for (int i = 0; i < n; ++i) {
    const double u = (i - centre) / half_diagonal;
    v[static_cast<std::size_t>(i)] = static_cast<float>(std::exp(-k * u * u));
  }
  return v;
}

// Per channel: the transmission of wall, lumen and glass, the light at the
// image centre in electrons, and electrons to the ISP's 0..1 scale.
struct ChannelResponse {
  float wall[3], lumen[3], glass[3], light[3], digital[3];
};

ChannelResponse channel_response(const SectionConditions& c, const hal::CameraSettings& s, const SensorModel& sensor) {
  ChannelResponse r;
  const double exposure_ratio = static_cast<double>(s.exposure_us) / sensor.reference_exposure_us;
  const double colour_gain[3] = {s.colour_gains.red, 1.0, s.colour_gains.blue};
  for (int k = 0; k < 3; ++k) {
    r.wall[k] = static_cast<float>(std::exp(-c.stain_intensity * kWallAbsorbance[k]));
    r.lumen[k] = std::exp(-kLumenAbsorbance[k]);
    r.glass[k] = std::exp(-kGlassAbsorbance[k]);
    r.light[k] = static_cast<float>(sensor.full_well_electrons * c.illumination_gain * c.white_balance[k] * exposure_ratio);
    r.digital[k] = static_cast<float>(s.analogue_gain / sensor.full_well_electrons * colour_gain[k] *
                                      s.brightness_percent / 100.0);
  }
  return r;
}

// Everything a section's exposure reads per pixel, computed once per section.
struct ExposureTables {
  static constexpr int kLevels = 4096;      // tone table steps over the full well
  static constexpr int kSigmaSteps = 1024;  // noise table steps over the full well

  ExposureTables(int w, int h, const SectionConditions& c, const hal::CameraSettings& s, const SensorModel& sensor)
      : response(channel_response(c, s, sensor)),
        full_well(static_cast<float>(sensor.full_well_electrons)),
        electrons_per_step(full_well / kLevels),
        steps_per_electron(1.0f / electrons_per_step),
        sigma_scale(kSigmaSteps / full_well),
        saturation(static_cast<float>(s.saturation)) {
    // Vignetting as exp(-k r^2), separable in x and y, losing the given fraction at the corners.
    const double half_diag = 0.5 * std::hypot(w - 1, h - 1);
    const double k = c.vignetting_corner_loss > 0 ? -std::log(1.0 - c.vignetting_corner_loss) : 0.0;
    vx = falloff(w, 0.5 * (w - 1), half_diag, k);
    vy = falloff(h, 0.5 * (h - 1), half_diag, k);

    // The well's saturation, the gains, black and white levels and gamma,
    // through one table per channel indexed by the electron count: the only
    // per-pixel work left after the noise is a clamp and a look-up.
    const double black = s.black_level_percent / 100.0, white = s.white_level_percent / 100.0;
    for (int ch = 0; ch < 3; ++ch) {
      tone[ch].resize(kLevels + 1);
      for (int i = 0; i <= kLevels; ++i) {
        const double level = std::min(1.0, i * static_cast<double>(electrons_per_step) * response.digital[ch]);
        const double v = std::clamp((level - black) / (white - black), 0.0, 1.0);
        tone[ch][static_cast<std::size_t>(i)] = static_cast<float>(std::pow(v, s.gamma));
      }
    }

    // Photon noise has sigma = sqrt(electrons + read^2); a table over the
    // electron count (1/1024 of the full well per step) replaces the sqrt.
    const float read2 = static_cast<float>(sensor.read_noise_electrons * sensor.read_noise_electrons);
    sigma.resize(kSigmaSteps + 2);
    for (int i = 0; i <= kSigmaSteps + 1; ++i)
      sigma[static_cast<std::size_t>(i)] = std::sqrt(static_cast<float>(i) / sigma_scale + read2);
  }

  const ChannelResponse response;
  const float full_well, electrons_per_step, steps_per_electron, sigma_scale, saturation;
  std::vector<float> vx, vy;
  std::vector<float> tone[3];
  std::vector<float> sigma;
};

// Row `row` of channel ch: light to electrons, in passes the compiler
// vectorises (the noise and the tone, whose table look-ups cannot be, follow).
void light_to_electrons(const OpticalImage& o, const ExposureTables& t, std::size_t row, float vrow, int ch, float* el) {
  const int w = o.width;
  const float* cov = o.coverage.data() + row;
  const std::uint8_t* tissue = o.tissue.data() + row;
  const float* vx = t.vx.data();
  const float dt = t.response.wall[ch] - t.response.lumen[ch];
  const float l = t.response.light[ch] * vrow;
  const float lumen = t.response.lumen[ch], glass = t.response.glass[ch];
  for (int x = 0; x < w; ++x) el[x] = (tissue[x] != 0 ? lumen + cov[x] * dt : glass) * l * vx[x];
  if (!o.factor.empty()) {
    const float* f = o.factor.data() + row * 3 + static_cast<std::size_t>(ch);
    for (int x = 0; x < w; ++x) el[x] *= f[static_cast<std::size_t>(x) * 3];
  }
}

void add_shot_noise(const ExposureTables& t, const float* normals, int w, float* el) {
  for (int x = 0; x < w; ++x) {
    const int i = std::min(static_cast<int>(el[x] * t.sigma_scale), ExposureTables::kSigmaSteps + 1);
    el[x] += t.sigma[static_cast<std::size_t>(i)] * normals[x];
  }
}

// Electrons to the channel's 0..1 value through its tone table.
void tone_map(const ExposureTables& t, int ch, const float* el, int w, float* out) {
  constexpr float kTop = static_cast<float>(ExposureTables::kLevels);
  const float* tone = t.tone[ch].data();
  for (int x = 0; x < w; ++x) {
    const float step = std::min(std::max(el[x] * t.steps_per_electron, 0.0f), kTop);
    out[x] = tone[static_cast<int>(step + 0.5f)];  // via int: float to size_t is a slow branchy sequence on x86-64
  }
}

// Saturation about the luma (Rec. 601 weights), as an ISP does, into 8-bit
// RGB; min and max rather than std::clamp keep the loop free of branches.
void saturate_to_rgb(const float* r, const float* g, const float* b, float sat, int w, std::uint8_t* out) {
  for (int x = 0; x < w; ++x) {
    const float luma = 0.299f * r[x] + 0.587f * g[x] + 0.114f * b[x];
    const float v[3] = {r[x], g[x], b[x]};
    for (int ch = 0; ch < 3; ++ch) {
      const float sv = std::min(std::max(luma + sat * (v[ch] - luma), 0.0f), 1.0f);
      out[x * 3 + ch] = static_cast<std::uint8_t>(static_cast<int>(sv * 255.0f + 0.5f));
    }
  }
}

}  // namespace

void expose(const OpticalImage& o, const SectionConditions& c, const hal::CameraSettings& s,
            const SensorModel& sensor, bool noise, std::uint64_t noise_seed, ImageU8& rgb) {
  const int w = o.width, h = o.height;
  rgb.reshape(w, h, 3);  // every pixel is written below
  const ExposureTables tables(w, h, c, s, sensor);

  // One row at a time, one plane per channel; saturation then mixes the three.
  std::vector<float> plane[3];
  for (auto& p : plane) p.resize(static_cast<std::size_t>(w));
  const NormalTable& normals = NormalTable::instance();
  Rng offsets(noise_seed);
  std::vector<float> electrons(static_cast<std::size_t>(w));
  for (int y = 0; y < h; ++y) {
    const std::size_t row = static_cast<std::size_t>(y) * static_cast<std::size_t>(w);
    const float vrow = tables.vy[static_cast<std::size_t>(y)];
    for (int ch = 0; ch < 3; ++ch) {
      light_to_electrons(o, tables, row, vrow, ch, electrons.data());
      if (noise) add_shot_noise(tables, normals.at(offsets.next()), w, electrons.data());
      tone_map(tables, ch, electrons.data(), w, plane[ch].data());
    }
    saturate_to_rgb(plane[0].data(), plane[1].data(), plane[2].data(), tables.saturation, w, rgb.row(y));
  }
}

}  // namespace wood3d::sim
