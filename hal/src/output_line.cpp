// SPDX-License-Identifier: AGPL-3.0-or-later
#include "wood3d/hal/output_line.h"

namespace wood3d::hal {

Status OutputLine::set_level(bool asserted) {
  WOOD3D_RETURN_IF_ERROR(do_set_level(asserted).with_context("output line " + name()));
  level_ = asserted;
  return Status::ok();
}

Status OutputLine::pulse(Nanos width) {
  if (width <= Nanos::zero()) return invalid_argument("output line " + name() + ": pulse width must be positive");
  const Status raised = set_level(true);
  if (!raised.is_ok()) {
    (void)set_level(false);
    return raised;
  }
  clock_.sleep_for(width);
  return set_level(false);
}

}  // namespace wood3d::hal
