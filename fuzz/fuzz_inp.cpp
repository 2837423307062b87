// SPDX-License-Identifier: AGPL-3.0-or-later
// read_inp (what `wood3d analyze` reads) on arbitrary decks.
#include "fuzz_input.h"
#include "wood3d/mesh/inp_reader.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::filesystem::path p = wood3d::fuzz::write_input("m.inp", data, size);
  (void)wood3d::mesh::read_inp(p);
  return 0;
}
