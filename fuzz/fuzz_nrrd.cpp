// SPDX-License-Identifier: AGPL-3.0-or-later
// read_nrrd on arbitrary bytes: an error or a volume, never a crash, a hang
// or more memory than the limit allows (1 MiB of voxels here: larger
// volumes take the same path, only slower).
#include "fuzz_input.h"
#include "wood3d/pipeline/volume.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::filesystem::path p = wood3d::fuzz::write_input("v.nrrd", data, size);
  wood3d::pipeline::NrrdInfo info;
  (void)wood3d::pipeline::read_nrrd(p, {std::uint64_t{1} << 20, {}}, &info);
  return 0;
}
