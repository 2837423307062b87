// SPDX-License-Identifier: AGPL-3.0-or-later
// The simulated camera's response: transmitted light -> electrons (with shot
// and read noise) -> analogue gain and saturation -> the ISP's colour gains,
// brightness, black and white levels, gamma and saturation -> 8-bit RGB.
// Everything the camera settings name is honoured here.

#include <algorithm>
#include <array>
#include <cmath>
#include <vector>

#include "optics.h"
#include "wood3d/sim/random.h"

namespace wood3d::sim {
namespace {

// 4096 equally likely values of a standard normal (the quantiles of their
// cell centres): one table look-up per noise sample instead of a log, a sqrt
// and a cosine. The tails are cut at about 3.5 sigma, which no test of the
// pipeline can tell from a real sensor.
const std::array<float, 4096>& normal_table() {
  static const std::array<float, 4096> table = [] {
    std::array<float, 4096> t{};
    for (std::size_t i = 0; i < t.size(); ++i) {
      const double p = (static_cast<double>(i) + 0.5) / static_cast<double>(t.size());
      // Inverse normal CDF by bisection on erfc: built once, precision is free.
      double lo = -10, hi = 10;
      for (int it = 0; it < 80; ++it) {
        const double mid = 0.5 * (lo + hi);
        (0.5 * std::erfc(-mid / std::sqrt(2.0)) < p ? lo : hi) = mid;
      }
      t[i] = static_cast<float>(0.5 * (lo + hi));
    }
    return t;
  }();
  return table;
}

// Five 12-bit table indices from every 64-bit draw.
class NormalStream {
 public:
  explicit NormalStream(std::uint64_t seed) : rng_(seed), table_(normal_table()) {}
  float next() {
    if (left_ == 0) {
      bits_ = rng_.next();
      left_ = 5;
    }
    const auto i = static_cast<std::size_t>(bits_ & 0xFFF);
    bits_ >>= 12;
    --left_;
    return table_[i];
  }

 private:
  Rng rng_;
  const std::array<float, 4096>& table_;
  std::uint64_t bits_ = 0;
  int left_ = 0;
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
  rgb = ImageU8(w, h, 3);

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

  // Black and white levels, then gamma, through one table over [0, 1].
  constexpr int kLevels = 4096;
  std::vector<float> tone(kLevels + 1);
  const double black = s.black_level_percent / 100.0, white = s.white_level_percent / 100.0;
  for (int i = 0; i <= kLevels; ++i) {
    const double v = std::clamp((static_cast<double>(i) / kLevels - black) / (white - black), 0.0, 1.0);
    tone[static_cast<std::size_t>(i)] = static_cast<float>(std::pow(v, s.gamma));
  }
  const float sat = static_cast<float>(s.saturation);

  NormalStream normals(noise_seed);
  for (int y = 0; y < h; ++y) {
    const std::size_t row = static_cast<std::size_t>(y) * static_cast<std::size_t>(w);
    std::uint8_t* out = rgb.row(y);
    for (int x = 0; x < w; ++x) {
      const std::size_t i = row + static_cast<std::size_t>(x);
      const float cov = o.coverage[i];
      const bool tissue = o.tissue[i] != 0;
      const float vig = vx[static_cast<std::size_t>(x)] * vy[static_cast<std::size_t>(y)];
      float v[3];
      for (int ch = 0; ch < 3; ++ch) {
        float t = tissue ? tl[ch] + cov * (tw[ch] - tl[ch]) : tg[ch];
        if (!o.factor.empty()) t *= o.factor[i * 3 + static_cast<std::size_t>(ch)];
        float electrons = t * light[ch] * vig;
        if (noise) electrons += std::sqrt(electrons + read2) * normals.next();
        electrons = std::clamp(electrons, 0.0f, full_well);  // the well saturates
        const float level = std::min(electrons * digital[ch], 1.0f);
        v[ch] = tone[static_cast<std::size_t>(level * kLevels + 0.5f)];
      }
      // Saturation about the luma (Rec. 601 weights), as an ISP does.
      const float luma = 0.299f * v[0] + 0.587f * v[1] + 0.114f * v[2];
      for (int ch = 0; ch < 3; ++ch) {
        const float sv = std::clamp(luma + sat * (v[ch] - luma), 0.0f, 1.0f);
        out[x * 3 + ch] = static_cast<std::uint8_t>(sv * 255.0f + 0.5f);
      }
    }
  }
}

}  // namespace wood3d::sim
