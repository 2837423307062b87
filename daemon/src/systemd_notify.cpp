// SPDX-License-Identifier: AGPL-3.0-or-later
#include "systemd_notify.h"

#include <systemd/sd-daemon.h>

namespace wood3d::daemon {

void notify_systemd(const std::string& state) { sd_notify(0, state.c_str()); }

}  // namespace wood3d::daemon
