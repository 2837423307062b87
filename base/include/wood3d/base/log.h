// SPDX-License-Identifier: AGPL-3.0-or-later
#pragma once

// Logging by category and level to stderr. Log once, where the context is;
// wrappers return a Status and let the caller decide. Never log in tight loops.

#include <string>
#include <string_view>

namespace wood3d {

enum class LogLevel { kDebug = 0, kInfo = 1, kWarning = 2, kError = 3, kOff = 4 };

// Messages below this level are dropped. Default: kInfo, or the value of the
// WOOD3D_LOG environment variable (debug|info|warning|error|off).
void set_log_level(LogLevel level);
LogLevel log_level();

// "2026-12-12T14:40:01.123Z W camera: no frame within 500 ms" (wall time only
// for the reader; nothing in wood3d computes with it).
void log_message(LogLevel level, std::string_view category, const std::string& message);

inline void log_debug(std::string_view cat, const std::string& m) { log_message(LogLevel::kDebug, cat, m); }
inline void log_info(std::string_view cat, const std::string& m) { log_message(LogLevel::kInfo, cat, m); }
inline void log_warning(std::string_view cat, const std::string& m) { log_message(LogLevel::kWarning, cat, m); }
inline void log_error(std::string_view cat, const std::string& m) { log_message(LogLevel::kError, cat, m); }

}  // namespace wood3d
