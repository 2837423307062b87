// SPDX-License-Identifier: AGPL-3.0-or-later
#include "wood3d/report/json_forms.h"

namespace wood3d::report {

using nlohmann::ordered_json;

ordered_json affine_json(const Affine2& a) {
  return ordered_json::array({ordered_json::array({a.m[0][0], a.m[0][1], a.m[0][2]}),
                              ordered_json::array({a.m[1][0], a.m[1][1], a.m[1][2]})});
}

ordered_json disturbances_json(const sim::Disturbances& d) {
  ordered_json j;
  j["motion"] = {{"on", d.motion}, {"max_shift_px", d.max_shift_px}, {"max_rotation_deg", d.max_rotation_deg},
                 {"min_scale", d.min_scale}, {"max_scale", d.max_scale}};
  j["illumination"] = {{"on", d.illumination}, {"range", d.illumination_range}};
  j["stain"] = {{"on", d.stain}, {"range", d.stain_range}};
  j["white_balance"] = {{"on", d.white_balance}, {"range", d.white_balance_range}};
  j["vignetting"] = {{"on", d.vignetting}, {"corner_loss", d.vignetting_corner_loss}};
  j["noise"] = {{"on", d.noise}};
  j["defocus"] = {{"on", d.defocus}, {"min_sigma_px", d.min_defocus_px}, {"max_sigma_px", d.max_defocus_px}};
  j["defects"] = {{"on", d.defects},         {"torn_rate", d.torn_rate},       {"fold_rate", d.fold_rate},
                  {"dust_rate", d.dust_rate}, {"bubble_rate", d.bubble_rate},   {"missing_rate", d.missing_rate},
                  {"repeated_rate", d.repeated_rate}};
  j["distortion"] = {{"on", d.distortion},
                     {"max_compression", d.max_compression},
                     {"max_wave_amplitude_px", d.max_wave_amplitude_px},
                     {"wave_amplitude_per_wavelength", d.wave_amplitude_per_wavelength},
                     {"wavelength_px", {d.min_wavelength_px, d.max_wavelength_px}},
                     {"waves", d.waves},
                     {"wrinkle_rate", d.wrinkle_rate},
                     {"max_wrinkle_amplitude_px", d.max_wrinkle_amplitude_px}};
  return j;
}

ordered_json conditions_json(const sim::SectionConditions& c) {
  ordered_json j;
  j["slide"] = c.slide;
  j["physical_section"] = c.physical;
  j["z_um"] = c.z_um;
  j["repeated"] = c.repeated;
  j["previous_section_lost"] = c.skipped_one;
  j["pose"] = {{"shift_x_px", c.pose.shift_x_px}, {"shift_y_px", c.pose.shift_y_px},
               {"rotation_deg", c.pose.rotation_deg}, {"scale", c.pose.scale}};
  j["illumination_gain"] = c.illumination_gain;
  j["stain_intensity"] = c.stain_intensity;
  j["white_balance"] = ordered_json::array({c.white_balance[0], c.white_balance[1], c.white_balance[2]});
  j["defocus_sigma_px"] = c.defocus_sigma_px;
  j["vignetting_corner_loss"] = c.vignetting_corner_loss;
  ordered_json defects = ordered_json::array();
  for (const sim::Defect& d : c.defects) {
    defects.push_back({{"kind", sim::defect_name(d.kind)}, {"cx", d.cx}, {"cy", d.cy}, {"radius", d.radius},
                       {"angle_rad", d.angle_rad}});
  }
  j["defects"] = defects;
  // The section as mounted -> the block face, in specimen µm (sim/distortion.h).
  const sim::SectionDistortion& s = c.distortion;
  ordered_json waves = ordered_json::array(), wrinkles = ordered_json::array(), stretches = ordered_json::array();
  for (const sim::Wave& w : s.waves)
    waves.push_back({{"amplitude_um", {w.ax_um, w.ay_um}}, {"wave_vector_rad_per_um", {w.kx, w.ky}}, {"phase_rad", w.phase}});
  for (const sim::Wrinkle& w : s.wrinkles)
    wrinkles.push_back({{"point_um", {w.cx_um, w.cy_um}}, {"normal", {w.nx, w.ny}}, {"width_um", w.width_um}, {"amplitude_um", w.amp_um}});
  for (const sim::Stretch& t : s.stretches)
    stretches.push_back({{"centre_um", {t.cx_um, t.cy_um}}, {"radius_um", t.radius_um}, {"amplitude_um", t.amp_um}});
  j["distortion"] = {{"compression", s.compression}, {"knife_angle_rad", s.knife_angle_rad}, {"waves", waves},
                     {"wrinkles", wrinkles}, {"stretches", stretches}};
  return j;
}

}  // namespace wood3d::report
