// SPDX-License-Identifier: AGPL-3.0-or-later
#pragma once

// The small text tools every parser of ours uses: trimming, splitting a
// comma list, reading numbers exactly (the whole field or nothing), and the
// short form a number takes in our messages and tables.

#include <cstddef>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

namespace wood3d {

// `s` without the spaces, tabs, CRs and LFs at either end.
std::string_view trim(std::string_view s);

// The fields of `s` between `separator`s, each trimmed; "" gives no field,
// "a," gives "a" and "" (an empty field is the caller's to refuse).
std::vector<std::string_view> split(std::string_view s, char separator);

// The whole of `s` (trimmed) as a finite number, or nothing.
std::optional<double> parse_double(std::string_view s);

// Exactly `count` comma-separated finite numbers, or nothing.
std::optional<std::vector<double>> parse_number_list(std::string_view s, std::size_t count);

// `v` with six significant digits (printf's %.6g): "0.47", "1e-06", "nan".
std::string format_number(double v);

}  // namespace wood3d
