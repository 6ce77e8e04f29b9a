// Fuzz harness for the model-file reader (model_file.h): LoadPredictorModel on the input as a
// file. A model file ends in the CRC-32 of every byte before it, which a mutation almost never
// keeps right, so an input whose last 4 bytes are not that CRC is loaded a second time with them
// replaced by it: the first load meets the magic, version, length and checksum checks, the
// second gets past them to the JSON header, the sizes and the parameters. InputError is the
// documented answer to a bad file and is caught; anything else is a defect.
#include <zlib.h>

#include <cstdint>
#include <cstring>
#include <string>

#include "foresight/predictor/error.h"
#include "foresight/predictor/model_file.h"
#include "fuzz_util.h"

namespace {

void Load(const std::string& bytes) {
  try {
    foresight::LoadPredictorModel(
        foresight::fuzz::WriteScratchFile("input.fsgp", bytes.data(), bytes.size()));
  } catch (const foresight::InputError&) {
  }
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  std::string bytes(reinterpret_cast<const char*>(data), size);
  Load(bytes);
  if (size < 4) return 0;
  // Little-endian, as the writer stores it (model_file.h).
  const std::uint32_t crc =
      static_cast<std::uint32_t>(crc32(0L, data, static_cast<uInt>(size - 4)));
  const unsigned char sealed[4] = {
      static_cast<unsigned char>(crc), static_cast<unsigned char>(crc >> 8),
      static_cast<unsigned char>(crc >> 16), static_cast<unsigned char>(crc >> 24)};
  if (std::memcmp(data + size - 4, sealed, 4) == 0) return 0;
  bytes.replace(size - 4, 4, reinterpret_cast<const char*>(sealed), 4);
  Load(bytes);
  return 0;
}
