#pragma once
// JSON Schema validation (valijson) with messages a user can act on: every problem names the
// field by its path (scene.protocol.phi) and says what the schema allows there. The same
// schema also supplies defaults and the type each number is normalised to, so "1" and "1.0"
// are the same input.
#include <memory>
#include <string>
#include <string_view>

#include <nlohmann/json.hpp>

namespace grains {

class SchemaValidator {
 public:
  // name: a schema embedded from schemas/ at build time ("scene.schema.json").
  explicit SchemaValidator(std::string_view name);
  ~SchemaValidator();
  SchemaValidator(const SchemaValidator&) = delete;
  SchemaValidator& operator=(const SchemaValidator&) = delete;

  // Converts integral floats at "integer" fields to integers and integers at "number"
  // fields to floats; fills in "default" values inside the objects that are present.
  void normalize(nlohmann::json& doc) const;

  // Throws InputError listing every problem. root: the name used for the document in messages.
  void validate(const nlohmann::json& doc, const std::string& root) const;

  const nlohmann::json& schema() const { return schema_doc_; }

  // The subschema for a path of keys (resolving $ref and if/then against doc); null if none.
  const nlohmann::json* subschema(const nlohmann::json& doc, const std::vector<std::string>& path) const;
  // "number, 0.01 <= value <= 0.74" and the like.
  static std::string describe_allowed(const nlohmann::json& subschema);

 private:
  const nlohmann::json& resolve(const nlohmann::json& node) const;
  const nlohmann::json* child(const nlohmann::json& node, const nlohmann::json* instance,
                              const std::string& key) const;
  void normalize_node(nlohmann::json& value, const nlohmann::json& node) const;

  nlohmann::json schema_doc_;
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

// Reads and parses a JSON file; InputError with line and column on a syntax error.
nlohmann::json read_json_file(const std::string& path, const std::string& what);
nlohmann::json parse_json_text(const std::string& text, const std::string& what);

}  // namespace grains
