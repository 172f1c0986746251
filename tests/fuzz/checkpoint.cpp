// Checkpoints (training/checkpoint.hpp) through the VQ-VAE's loader: the container, the config it embeds and the
// weights checked against the model that config builds. The bytes are read as they are, and with their trailing
// checksum recomputed, so that mutations reach the table, config and shape checks behind it.
#include <cstring>

#include "training/vqvae_training.hpp"
#include "pipeline/core/io.hpp"
#include "tests/fuzz/fuzz_target.hpp"

bool funco::fuzz::fuzz_one(std::string_view bytes) {
  const bool ok = accepts([&] { nn::load_vqvae(scratch_file("fuzz.ckpt", bytes)); });
  if (bytes.size() >= 8) {
    std::string sealed(bytes);
    const uint64_t h = hash64(sealed.data(), sealed.size() - 8);
    std::memcpy(sealed.data() + sealed.size() - 8, &h, 8);
    accepts([&] { nn::load_vqvae(scratch_file("fuzz-sealed.ckpt", sealed)); });
  }
  return ok;
}
