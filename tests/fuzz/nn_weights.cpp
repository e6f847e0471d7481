// The weight loader on arbitrary bytes: the safetensors parser, then (for files that parse)
// the network builder's name/shape/metadata checks, and the .npy reader. Only hida::Error may
// come out.
#include "fuzz_input.hpp"
#include "hida/core/error.hpp"
#include "nn/network.hpp"
#include "nn/npz.hpp"
#include "nn/safetensors.hpp"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  try {
    const hida::nn::SafeTensors st =
        hida::nn::SafeTensors::parse(std::vector<uint8_t>(data, data + size), "fuzz");
    (void)hida::nn::Network::load(st);
  } catch (const hida::Error&) {}
  try {
    (void)hida::nn::read_npy(fuzz_input_file(data, size, ".npy"));
  } catch (const hida::Error&) {}
  return 0;
}
