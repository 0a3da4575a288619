#pragma once
// Job identity: a job is its scene. The id is the SHA-256 of the canonical scene JSON (keys
// sorted, no spaces, numbers already normalised to their schema type by SchemaValidator, so
// 1 and 1.0 or reordered keys give the same id). Fields that say how to run a job but not
// what it computes (threads, progress interval) are left out, so changing resources never
// makes new jobs. The state point is the same scene without the seed: the realisations of
// one state point share it.
#include <string>

#include <nlohmann/json.hpp>

namespace grains::campaign {

// Scene paths that are not part of a job's identity.
inline constexpr const char* kResourceFields[] = {"threads", "run.progress_every_seconds"};
// Kept in a job's scene but not hashed: how the engine chose run.dt (run.dt itself is hashed:
// a chosen dt and an equal given one are the same job).
inline constexpr const char* kUnhashedFields[] = {"run.dt_rule"};

// The scene as hashed: resource fields removed, -0.0 written as 0.0.
nlohmann::json identity_scene(const nlohmann::json& normalized_scene);
// Compact, key-sorted dump of a JSON value.
std::string canonical_dump(const nlohmann::json& value);
// Lower-case hex SHA-256 of bytes (OpenSSL EVP).
std::string sha256_hex(const std::string& bytes);

// 32 hex digits (128 bits) of the hash of identity_scene(scene).
std::string job_id(const nlohmann::json& normalized_scene);
// The same without particles.seed: shared by the realisations of a state point.
std::string state_point_id(const nlohmann::json& normalized_scene);

inline constexpr std::size_t kIdLength = 32;

}  // namespace grains::campaign
