#include "io/checkpoint.hpp"

#include <fcntl.h>
#include <unistd.h>

#include <cerrno>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <sstream>

namespace grains {

namespace {
constexpr char kMagic[8] = {'G', 'R', 'A', 'I', 'N', 'S', 'C', 'K'};
constexpr std::uint32_t kFormat = 1;

std::uint64_t fnv1a(const std::string& s) {
  std::uint64_t h = 1469598103934665603ull;
  for (unsigned char c : s) {
    h ^= c;
    h *= 1099511628211ull;
  }
  return h;
}
}  // namespace

void truncate_for_resume(const std::string& path, std::uintmax_t checkpoint_bytes) {
  std::error_code ec;
  const std::uintmax_t size = std::filesystem::file_size(path, ec);
  if (ec)
    throw CheckpointError("cannot resume: " + path + " (" + ec.message() + ") holds the rows written before the checkpoint (" +
                          std::to_string(checkpoint_bytes) + " bytes), which the checkpoint does not; resume from a " +
                          "complete copy of the job directory, or start the job again from its scene (a campaign run " +
                          "does that by itself)");
  if (size < checkpoint_bytes)
    throw CheckpointError("cannot resume: " + path + " has " + std::to_string(size) + " bytes, the checkpoint recorded " +
                          std::to_string(checkpoint_bytes) + " (the file is older than the checkpoint or was cut); " +
                          "start the job again from its scene (a campaign run does that by itself)");
  std::filesystem::resize_file(path, checkpoint_bytes);
}

void write_file_atomically(const std::string& path, const std::string& bytes) {
  const std::string tmp = path + ".tmp";
  const int fd = ::open(tmp.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
  if (fd < 0) throw std::runtime_error("cannot write " + tmp + ": " + std::strerror(errno));
  std::size_t done = 0;
  while (done < bytes.size()) {
    const ssize_t w = ::write(fd, bytes.data() + done, bytes.size() - done);
    if (w < 0) {
      if (errno == EINTR) continue;
      ::close(fd);
      throw std::runtime_error("cannot write " + tmp + ": " + std::strerror(errno));
    }
    done += static_cast<std::size_t>(w);
  }
  ::fsync(fd);
  ::close(fd);
  if (std::rename(tmp.c_str(), path.c_str()) != 0)
    throw std::runtime_error("cannot rename " + tmp + " to " + path + ": " + std::strerror(errno));
}

void write_checkpoint(const std::string& path, const CheckpointHeader& header, const std::string& payload) {
  BinaryWriter w;
  for (char c : kMagic) w.put(c);
  w.put(kFormat);
  w.put_string(header.code_version);
  w.put_string(header.scene);
  w.put_string(payload);
  const std::uint64_t sum = fnv1a(w.bytes());
  w.put(sum);
  write_file_atomically(path, w.bytes());
}

std::string read_checkpoint(const std::string& path, const CheckpointHeader& expected) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw CheckpointError("cannot read " + path);
  std::stringstream ss;
  ss << in.rdbuf();
  const std::string bytes = ss.str();
  if (bytes.size() < sizeof(kMagic) + sizeof(std::uint64_t) || std::memcmp(bytes.data(), kMagic, sizeof(kMagic)) != 0)
    throw CheckpointError(path + " is not a grains checkpoint (or is truncated)");
  std::uint64_t stored;
  std::memcpy(&stored, bytes.data() + bytes.size() - sizeof(stored), sizeof(stored));
  const std::string body = bytes.substr(0, bytes.size() - sizeof(stored));
  if (fnv1a(body) != stored) throw CheckpointError(path + " is corrupted or truncated (checksum mismatch)");
  BinaryReader r(body.data(), body.size());
  for (std::size_t k = 0; k < sizeof(kMagic); ++k) r.get<char>();
  const auto format = r.get<std::uint32_t>();
  if (format != kFormat)
    throw CheckpointError(path + " has checkpoint format " + std::to_string(format) + "; this grains reads format " +
                          std::to_string(kFormat));
  const std::string version = r.get_string();
  const std::string scene = r.get_string();
  if (version != expected.code_version)
    throw CheckpointError(path + " was written by grains " + version + "; this is grains " + expected.code_version +
                          ". Results from two code versions must not be mixed: rerun the job from the start");
  if (scene != expected.scene)
    throw CheckpointError(path + " belongs to a different scene than the one given (the scene JSON differs); "
                          "resume it with its own scene.json or start a new run");
  return r.get_string();
}

}  // namespace grains
