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

}  // namespace

void expose(const OpticalImage& o, const SectionConditions& c, const hal::CameraSettings& s,
            const SensorModel& sensor, bool noise, std::uint64_t noise_seed, ImageU8& rgb) {
  const int w = o.width, h = o.height;
  rgb.reshape(w, h, 3);  // every pixel is written below

  float tw[3], tl[3], tg[3], light[3], digital[3];
  const double exposure_ratio = static_cast<double>(s.exposure_us) / sensor.reference_exposure_us;
  const double colour_gain[3] = {s.colour_gains.red, 1.0, s.colour_gains.blue};
  for (int k = 0; k < 3; ++k) {
    tw[k] = static_cast<float>(std::exp(-c.stain_intensity * kWallAbsorbance[k]));
    tl[k] = std::exp(-kLumenAbsorbance[k]);
    tg[k] = std::exp(-kGlassAbsorbance[k]);
    light[k] = static_cast<float>(sensor.full_well_electrons * c.illumination_gain * c.white_balance[k] * exposure_ratio);
    digital[k] = static_cast<float>(s.analogue_gain / sensor.full_well_electrons * colour_gain[k] *
                                    s.brightness_percent / 100.0);
  }
  const float read2 = static_cast<float>(sensor.read_noise_electrons * sensor.read_noise_electrons);
  const float full_well = static_cast<float>(sensor.full_well_electrons);

  // Vignetting as exp(-k r^2), separable in x and y, losing the given fraction at the corners.
  const double half_diag = 0.5 * std::hypot(w - 1, h - 1);
  const double k = c.vignetting_corner_loss > 0 ? -std::log(1.0 - c.vignetting_corner_loss) : 0.0;
  const std::vector<float> vx = falloff(w, 0.5 * (w - 1), half_diag, k);
  const std::vector<float> vy = falloff(h, 0.5 * (h - 1), half_diag, k);

  // The well's saturation, the gains, black and white levels and gamma,
  // through one table per channel indexed by the electron count: the only
  // per-pixel work left after the noise is a clamp and a look-up.
  constexpr int kLevels = 4096;
  const double black = s.black_level_percent / 100.0, white = s.white_level_percent / 100.0;
  const float electrons_per_step = full_well / kLevels;
  std::vector<float> tone[3];
  for (int ch = 0; ch < 3; ++ch) {
    tone[ch].resize(kLevels + 1);
    for (int i = 0; i <= kLevels; ++i) {
      const double level = std::min(1.0, i * static_cast<double>(electrons_per_step) * digital[ch]);
      const double v = std::clamp((level - black) / (white - black), 0.0, 1.0);
      tone[ch][static_cast<std::size_t>(i)] = static_cast<float>(std::pow(v, s.gamma));
    }
  }
  const float sat = static_cast<float>(s.saturation);

  // Photon noise has sigma = sqrt(electrons + read^2); a table over the
  // electron count (1/1024 of the full well per step) replaces the sqrt.
  constexpr int kSigmaSteps = 1024;
  const float sigma_scale = kSigmaSteps / full_well;
  std::vector<float> sigma(kSigmaSteps + 2);
  for (int i = 0; i <= kSigmaSteps + 1; ++i)
    sigma[static_cast<std::size_t>(i)] = std::sqrt(static_cast<float>(i) / sigma_scale + read2);

  // One row at a time, one plane per channel; saturation then mixes the three.
  constexpr float kTop = static_cast<float>(kLevels);
  const float steps_per_electron = 1.0f / electrons_per_step;
  std::vector<float> plane[3];
  for (auto& p : plane) p.resize(static_cast<std::size_t>(w));
  const NormalTable& normals = NormalTable::instance();
  Rng offsets(noise_seed);
  std::vector<float> electrons(static_cast<std::size_t>(w));
  for (int y = 0; y < h; ++y) {
    const std::size_t row = static_cast<std::size_t>(y) * static_cast<std::size_t>(w);
    const float* cov = o.coverage.data() + row;
    const std::uint8_t* tissue = o.tissue.data() + row;
    const float vrow = vy[static_cast<std::size_t>(y)];
    float* el = electrons.data();
    for (int ch = 0; ch < 3; ++ch) {
      // Light -> electrons in passes the compiler vectorises; then the noise
      // and the tone, whose table look-ups cannot be.
      const float dt = tw[ch] - tl[ch];
      const float l = light[ch] * vrow;
      const float lumen = tl[ch], glass = tg[ch];
      for (int x = 0; x < w; ++x)
        el[x] = (tissue[x] != 0 ? lumen + cov[x] * dt : glass) * l * vx[static_cast<std::size_t>(x)];
      if (!o.factor.empty()) {
        const float* f = o.factor.data() + row * 3 + static_cast<std::size_t>(ch);
        for (int x = 0; x < w; ++x) el[x] *= f[static_cast<std::size_t>(x) * 3];
      }
      if (noise) {
        const float* n = normals.at(offsets.next());
        for (int x = 0; x < w; ++x) {
          const int i = std::min(static_cast<int>(el[x] * sigma_scale), kSigmaSteps + 1);
          el[x] += sigma[static_cast<std::size_t>(i)] * n[x];
        }
      }
      float* e = plane[ch].data();
      const float* t = tone[ch].data();
      for (int x = 0; x < w; ++x) {
        const float step = std::min(std::max(el[x] * steps_per_electron, 0.0f), kTop);
        e[x] = t[static_cast<int>(step + 0.5f)];  // via int: float to size_t is a slow branchy sequence on x86-64
      }
    }
    // Saturation about the luma (Rec. 601 weights), as an ISP does; min and
    // max rather than std::clamp keep the loop free of branches.
    std::uint8_t* out = rgb.row(y);
    const float* r = plane[0].data();
    const float* g = plane[1].data();
    const float* b = plane[2].data();
    for (int x = 0; x < w; ++x) {
      const float luma = 0.299f * r[x] + 0.587f * g[x] + 0.114f * b[x];
      const float v[3] = {r[x], g[x], b[x]};
      for (int ch = 0; ch < 3; ++ch) {
        const float sv = std::min(std::max(luma + sat * (v[ch] - luma), 0.0f), 1.0f);
        out[x * 3 + ch] = static_cast<std::uint8_t>(static_cast<int>(sv * 255.0f + 0.5f));
      }
    }
  }
}

}  // namespace wood3d::sim
