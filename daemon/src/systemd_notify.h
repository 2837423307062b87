// SPDX-License-Identifier: AGPL-3.0-or-later
#pragma once
// sd_notify(3) for Type=notify: READY=1, STATUS=..., WATCHDOG=1. Without
// NOTIFY_SOCKET (not started by systemd) it does nothing.
#include <string>

namespace wood3d::daemon {

void notify_systemd(const std::string& state);

}  // namespace wood3d::daemon
