#include "campaign/job_identity.hpp"

#include <openssl/evp.h>

#include <array>
#include <memory>
#include <stdexcept>

namespace grains::campaign {

namespace {

void erase_path(nlohmann::json& doc, const std::string& dotted) {
  nlohmann::json* cur = &doc;
  std::size_t start = 0;
  while (true) {
    const std::size_t dot = dotted.find('.', start);
    const std::string key = dotted.substr(start, dot == std::string::npos ? std::string::npos : dot - start);
    if (!cur->is_object() || !cur->contains(key)) return;
    if (dot == std::string::npos) {
      cur->erase(key);
      return;
    }
    cur = &(*cur)[key];
    start = dot + 1;
  }
}

void positive_zeros(nlohmann::json& v) {
  if (v.is_number_float()) {
    if (v.get<double>() == 0.0) v = 0.0;  // -0.0 == 0.0
  } else if (v.is_structured()) {
    for (auto& x : v) positive_zeros(x);
  }
}

}  // namespace

nlohmann::json identity_scene(const nlohmann::json& normalized_scene) {
  nlohmann::json s = normalized_scene;
  for (const char* f : kResourceFields) erase_path(s, f);
  positive_zeros(s);
  return s;
}

std::string canonical_dump(const nlohmann::json& value) {
  // nlohmann::json keeps object keys sorted (std::map) and prints doubles in their shortest
  // round-trip form, so dump() without indentation is canonical.
  return value.dump(-1, ' ', false, nlohmann::json::error_handler_t::strict);
}

std::string sha256_hex(const std::string& bytes) {
  std::unique_ptr<EVP_MD_CTX, decltype(&EVP_MD_CTX_free)> ctx(EVP_MD_CTX_new(), &EVP_MD_CTX_free);
  std::array<unsigned char, EVP_MAX_MD_SIZE> digest{};
  unsigned int length = 0;
  if (!ctx || EVP_DigestInit_ex(ctx.get(), EVP_sha256(), nullptr) != 1 ||
      EVP_DigestUpdate(ctx.get(), bytes.data(), bytes.size()) != 1 ||
      EVP_DigestFinal_ex(ctx.get(), digest.data(), &length) != 1)
    throw std::runtime_error("SHA-256 failed (OpenSSL EVP)");
  static constexpr char hex[] = "0123456789abcdef";
  std::string out;
  out.reserve(2 * length);
  for (unsigned int k = 0; k < length; ++k) {
    out += hex[digest[k] >> 4];
    out += hex[digest[k] & 15];
  }
  return out;
}

namespace {
nlohmann::json hashed_scene(const nlohmann::json& normalized_scene) {
  nlohmann::json s = identity_scene(normalized_scene);
  for (const char* f : kUnhashedFields) erase_path(s, f);
  return s;
}
}  // namespace

std::string job_id(const nlohmann::json& normalized_scene) {
  return sha256_hex(canonical_dump(hashed_scene(normalized_scene))).substr(0, kIdLength);
}

std::string state_point_id(const nlohmann::json& normalized_scene) {
  nlohmann::json s = hashed_scene(normalized_scene);
  erase_path(s, "particles.seed");
  return sha256_hex(canonical_dump(s)).substr(0, kIdLength);
}

}  // namespace grains::campaign
