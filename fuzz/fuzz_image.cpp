// SPDX-License-Identifier: AGPL-3.0-or-later
// The image reader path of `wood3d process`: the header sizes (every TIFF
// page) and the decode, under a 1 Mpx limit, on arbitrary bytes.
#include "fuzz_input.h"
#include "wood3d/pipeline/image_io.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::filesystem::path p = wood3d::fuzz::write_input("i.img", data, size);
  const wood3d::Result<std::vector<wood3d::pipeline::ImageSize>> pages = wood3d::pipeline::read_image_sizes(p);
  const int n = pages.is_ok() ? static_cast<int>(std::min<std::size_t>(pages->size(), 4)) : 1;
  for (int page = 0; page < n; ++page) (void)wood3d::pipeline::read_image(p, 3, 1'000'000, page);
  return 0;
}
