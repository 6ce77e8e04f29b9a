// Implementation of foresight/predictor/gp_model_file.h.
#include "foresight/predictor/gp_model_file.h"

#include <zlib.h>

#include <bit>
#include <cstdio>
#include <cstring>
#include <sstream>

#include "foresight/predictor/error.h"
#include "foresight/predictor/file_util.h"

namespace foresight {

namespace {

static_assert(std::endian::native == std::endian::little, "the model format is little-endian");

constexpr const char* kMagic = "FORESIGHT-GP-MODEL";

std::uint32_t Crc32(const char* data, std::size_t n) {
  uLong crc = crc32(0L, Z_NULL, 0);
  while (n > 0) {
    const uInt chunk = static_cast<uInt>(std::min<std::size_t>(n, 1u << 30));
    crc = crc32(crc, reinterpret_cast<const Bytef*>(data), chunk);
    data += chunk;
    n -= chunk;
  }
  return static_cast<std::uint32_t>(crc);
}

void AppendDoubles(std::string* out, const double* p, std::size_t n) {
  out->append(reinterpret_cast<const char*>(p), n * sizeof(double));
  out->push_back('\n');
}

std::string DoubleText(double x) {
  char buf[40];
  std::snprintf(buf, sizeof(buf), "%.17g", x);
  return buf;
}

// Reads "key value" config lines into a GpConfig.
void SetConfigField(GpConfig* c, const std::string& key, const std::string& value,
                    const std::filesystem::path& path) {
  auto as_int = [&] { return std::stoi(value); };
  auto as_bool = [&] {
    if (value != "0" && value != "1")
      throw InputError(path, 0, "config " + key + ": expected 0 or 1");
    return value == "1";
  };
  if (key == "input_size")
    c->input_size = as_int();
  else if (key == "output_size")
    c->output_size = as_int();
  else if (key == "num_latents")
    c->num_latents = as_int();
  else if (key == "num_inducing")
    c->num_inducing = as_int();
  else if (key == "kernel") {
    if (!StringToGpKernel(value, &c->kernel))
      throw InputError(path, 0, "unknown kernel '" + value + "'");
  } else if (key == "linear_term")
    c->linear_term = as_bool();
  else if (key == "scaled_linear")
    c->scaled_linear = as_bool();
  else if (key == "shared_inducing")
    c->shared_inducing = as_bool();
  else if (key == "whitened")
    c->whitened = as_bool();
  else if (key == "jitter_u")
    c->jitter_u = std::stod(value);
  else if (key == "jitter_f")
    c->jitter_f = std::stod(value);
  else if (key == "jitter_y")
    c->jitter_y = std::stod(value);
  else if (key == "noise_floor")
    c->noise_floor = std::stod(value);
  else if (key == "cholesky_retry_jitter")
    c->cholesky_retry_jitter = std::stod(value);
  else if (key == "cholesky_max_retries")
    c->cholesky_max_retries = as_int();
  else
    throw InputError(path, 0, "unknown config key '" + key + "'");
}

class Reader {
 public:
  Reader(const std::string& bytes, std::size_t end, const std::filesystem::path& path)
      : b_(bytes), end_(end), path_(path) {}
  bool AtEnd() const { return pos_ >= end_; }
  std::string Line(const char* what) {
    const std::size_t nl = b_.find('\n', pos_);
    if (nl == std::string::npos || nl >= end_) throw Truncated(what);
    std::string line = b_.substr(pos_, nl - pos_);
    pos_ = nl + 1;
    return line;
  }
  const char* Bytes(std::size_t n, const char* what) {
    if (n > end_ - pos_ || end_ - pos_ - n < 1 || b_[pos_ + n] != '\n') throw Truncated(what);
    const char* p = b_.data() + pos_;
    pos_ += n + 1;
    return p;
  }
  InputError Truncated(const std::string& what) const {
    return InputError(path_, 0, "truncated or malformed model file (while reading " + what + ")");
  }

 private:
  const std::string& b_;
  std::size_t end_;
  std::size_t pos_ = 0;
  const std::filesystem::path& path_;
};

}  // namespace

std::string SerializeGpModel(const GpModelFile& model) {
  const GpConfig& c = model.params.config();
  std::string out;
  out += std::string(kMagic) + "\n";
  out += "version " + std::to_string(kGpModelFormatVersion) + "\n";
  auto cfg = [&](const char* key, const std::string& value) {
    out += std::string("config ") + key + " " + value + "\n";
  };
  cfg("input_size", std::to_string(c.input_size));
  cfg("output_size", std::to_string(c.output_size));
  cfg("num_latents", std::to_string(c.num_latents));
  cfg("num_inducing", std::to_string(c.num_inducing));
  cfg("kernel", GpKernelToString(c.kernel));
  cfg("linear_term", c.linear_term ? "1" : "0");
  cfg("scaled_linear", c.scaled_linear ? "1" : "0");
  cfg("shared_inducing", c.shared_inducing ? "1" : "0");
  cfg("whitened", c.whitened ? "1" : "0");
  cfg("jitter_u", DoubleText(c.jitter_u));
  cfg("jitter_f", DoubleText(c.jitter_f));
  cfg("jitter_y", DoubleText(c.jitter_y));
  cfg("noise_floor", DoubleText(c.noise_floor));
  cfg("cholesky_retry_jitter", DoubleText(c.cholesky_retry_jitter));
  cfg("cholesky_max_retries", std::to_string(c.cholesky_max_retries));
  for (const auto& [key, value] : model.meta) {
    FORESIGHT_THROW_UNLESS(!key.empty() && key.find_first_of(" \n") == std::string::npos,
                           "meta key '" + key + "' must be one word");
    out += "meta " + key + " " + std::to_string(value.size()) + "\n" + value + "\n";
  }
  for (const auto& [name, values] : model.arrays) {
    FORESIGHT_THROW_UNLESS(!name.empty() && name.find_first_of(" \n") == std::string::npos,
                           "array name '" + name + "' must be one word");
    out += "array " + name + " " + std::to_string(values.size()) + "\n";
    AppendDoubles(&out, values.data(), values.size());
  }
  out += "params " + std::to_string(model.params.num_groups()) + " " +
         std::to_string(model.params.layout().size) + "\n";
  AppendDoubles(&out, model.params.data().data(), model.params.data().size());
  char crc[32];
  std::snprintf(crc, sizeof(crc), "crc32 %08x\n", Crc32(out.data(), out.size()));
  out += crc;
  return out;
}

GpModelFile ParseGpModel(const std::string& bytes, const std::filesystem::path& path) {
  if (bytes.compare(0, std::strlen(kMagic) + 1, std::string(kMagic) + "\n") != 0) {
    throw InputError(path, 0, "not a Foresight GP model file (bad magic line)");
  }
  // The version comes before the checksum check, so that a newer file is named as such.
  {
    Reader head(bytes, bytes.size(), path);
    head.Line("the magic line");
    const std::string v = head.Line("the version");
    int version = -1;
    if (std::sscanf(v.c_str(), "version %d", &version) != 1) throw head.Truncated("the version");
    if (version != kGpModelFormatVersion) {
      throw InputError(path, 0,
                       "format version " + std::to_string(version) + ", expected " +
                           std::to_string(kGpModelFormatVersion));
    }
  }
  // Checksum: the last line is "crc32 xxxxxxxx\n" (15 bytes).
  constexpr std::size_t kCrcLine = 15;
  if (bytes.size() < kCrcLine || bytes.back() != '\n' ||
      bytes.compare(bytes.size() - kCrcLine, 6, "crc32 ") != 0) {
    throw InputError(path, 0, "truncated model file (no checksum line at the end)");
  }
  const std::size_t body = bytes.size() - kCrcLine;
  unsigned stored = 0;
  if (std::sscanf(bytes.c_str() + body, "crc32 %8x", &stored) != 1) {
    throw InputError(path, 0, "malformed checksum line");
  }
  if (stored != Crc32(bytes.data(), body)) {
    throw InputError(path, 0, "checksum mismatch: the file is corrupted");
  }
  Reader r(bytes, body, path);
  r.Line("the magic line");
  r.Line("the version");
  GpConfig config;
  GpModelFile model;
  bool have_params = false;
  while (!r.AtEnd()) {
    const std::string line = r.Line("a section header");
    std::istringstream is(line);
    std::string kind;
    is >> kind;
    if (kind == "config") {
      std::string key, value;
      is >> key >> value;
      try {
        SetConfigField(&config, key, value, path);
      } catch (const std::logic_error&) {
        throw InputError(path, 0, "config " + key + ": bad value '" + value + "'");
      }
    } else if (kind == "meta") {
      std::string key;
      std::size_t n = 0;
      if (!(is >> key >> n)) throw r.Truncated("a meta header");
      const std::string what = "meta " + key;
      const char* p = r.Bytes(n, what.c_str());
      model.meta[key] = std::string(p, n);
    } else if (kind == "array") {
      std::string name;
      std::size_t n = 0;
      if (!(is >> name >> n)) throw r.Truncated("an array header");
      const std::string what = "array " + name;
      const char* p = r.Bytes(n * sizeof(double), what.c_str());
      std::vector<double> values(n);
      std::memcpy(values.data(), p, n * sizeof(double));
      model.arrays[name] = std::move(values);
    } else if (kind == "params") {
      long long groups = -1, size = -1;
      if (!(is >> groups >> size) || groups < 0) throw r.Truncated("the params header");
      std::string error;
      if (!config.IsValid(&error)) throw InputError(path, 0, "invalid config: " + error);
      GpParameters params(config, static_cast<int>(groups));
      if (size != params.layout().size) {
        throw InputError(path, 0,
                         "params: " + std::to_string(size) +
                             " doubles per group, the config needs " +
                             std::to_string(params.layout().size));
      }
      const std::size_t n = static_cast<std::size_t>(params.data().size());
      const char* p = r.Bytes(n * sizeof(double), "the parameters");
      std::memcpy(params.data().data(), p, n * sizeof(double));
      model.params = std::move(params);
      have_params = true;
    } else {
      throw InputError(path, 0, "unknown section '" + kind + "'");
    }
  }
  if (!have_params) throw InputError(path, 0, "no params section");
  return model;
}

void WriteGpModelFile(const std::filesystem::path& path, const GpModelFile& model) {
  WriteFileAtomically(path, SerializeGpModel(model));
}

GpModelFile ReadGpModelFile(const std::filesystem::path& path) {
  return ParseGpModel(ReadFile(path), path);
}

}  // namespace foresight
