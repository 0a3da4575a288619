#pragma once
// Checkpoint files: a header (magic, format version, code version, the scene as run), the
// payload, and a checksum. Written atomically (temporary file, fsync, rename). A checkpoint
// from another code version or another scene, or one that is truncated or corrupted, is
// refused with a message saying which.
#include <cstdint>
#include <string>

#include "io/binary_io.hpp"

namespace grains {

struct CheckpointHeader {
  std::string code_version;
  std::string scene;  // canonical scene JSON (without the thread count)
};

void write_checkpoint(const std::string& path, const CheckpointHeader& header, const std::string& payload);

// Reads and verifies; throws CheckpointError. Returns the payload.
std::string read_checkpoint(const std::string& path, const CheckpointHeader& expected);

// On resume, an output the run appends to (time series, profiles, snapshots) is cut back to the
// length the checkpoint recorded: the rows after it will be written again. Throws
// CheckpointError, naming the file and the lengths, when it is missing or shorter (a job
// directory copied without it): those rows are not in the checkpoint.
void truncate_for_resume(const std::string& path, std::uintmax_t checkpoint_bytes);

// Writes a file atomically: path.tmp, flushed to disk, renamed over path.
void write_file_atomically(const std::string& path, const std::string& bytes);

}  // namespace grains
