#include "scene/schema_validator.hpp"

#include <algorithm>
#include <cmath>
#include <fstream>
#include <set>
#include <sstream>

#include <valijson/adapters/nlohmann_json_adapter.hpp>
#include <valijson/schema.hpp>
#include <valijson/schema_parser.hpp>
#include <valijson/validator.hpp>

#include "core/error.hpp"
#include "embedded_schemas.hpp"

namespace grains {

struct SchemaValidator::Impl {
  valijson::Schema schema;
};

namespace {

std::string number_text(const nlohmann::json& v) {
  if (v.is_number_integer() || v.is_number_unsigned()) return v.dump();
  std::ostringstream s;
  s << v.get<double>();
  return s.str();
}

std::string join_path(const std::string& root, const std::vector<std::string>& path) {
  std::string out = root;
  for (const std::string& k : path) {
    if (!k.empty() && std::all_of(k.begin(), k.end(), ::isdigit))
      out += "[" + k + "]";
    else
      out += "." + k;
  }
  return out;
}

// valijson context entries look like "<root>", "[particles]", "[0]".
std::vector<std::string> context_path(const std::vector<std::string>& context) {
  std::vector<std::string> out;
  for (const std::string& c : context) {
    if (c == "<root>") continue;
    std::string k = c;
    if (k.size() >= 2 && k.front() == '[' && k.back() == ']') k = k.substr(1, k.size() - 2);
    if (k.size() >= 2 && k.front() == '"' && k.back() == '"') k = k.substr(1, k.size() - 2);
    out.push_back(k);
  }
  return out;
}

const nlohmann::json* at_path(const nlohmann::json& doc, const std::vector<std::string>& path) {
  const nlohmann::json* cur = &doc;
  for (const std::string& k : path) {
    if (cur->is_object()) {
      auto it = cur->find(k);
      if (it == cur->end()) return nullptr;
      cur = &*it;
    } else if (cur->is_array()) {
      const std::size_t i = std::stoul(k);
      if (i >= cur->size()) return nullptr;
      cur = &(*cur)[i];
    } else {
      return nullptr;
    }
  }
  return cur;
}

// An if/then branch applies when every "const" in its "if" matches the instance.
bool branch_matches(const nlohmann::json& branch, const nlohmann::json& instance) {
  const auto it = branch["if"].find("properties");
  if (it == branch["if"].end()) return false;
  for (const auto& [prop, cond] : it->items())
    if (!cond.contains("const") || !instance.contains(prop) || instance[prop] != cond["const"]) return false;
  return true;
}

}  // namespace

SchemaValidator::SchemaValidator(std::string_view name) : impl_(std::make_unique<Impl>()) {
  const auto it = std::find_if(embedded::files.begin(), embedded::files.end(),
                               [&](const auto& f) { return f.first == name; });
  if (it == embedded::files.end()) throw std::logic_error("no embedded schema " + std::string(name));
  schema_doc_ = nlohmann::json::parse(it->second);
  valijson::SchemaParser parser;
  valijson::adapters::NlohmannJsonAdapter adapter(schema_doc_);
  parser.populateSchema(adapter, impl_->schema);
}

SchemaValidator::~SchemaValidator() = default;

const nlohmann::json& SchemaValidator::resolve(const nlohmann::json& node) const {
  const nlohmann::json* cur = &node;
  for (int guard = 0; guard < 16 && cur->is_object() && cur->contains("$ref"); ++guard) {
    const std::string ref = (*cur)["$ref"].get<std::string>();
    if (ref.rfind("#/", 0) != 0) break;
    cur = &schema_doc_.at(nlohmann::json::json_pointer(ref.substr(1)));
  }
  return *cur;
}

const nlohmann::json* SchemaValidator::child(const nlohmann::json& node_in,
                                             const nlohmann::json* instance,
                                             const std::string& key) const {
  const nlohmann::json& node = resolve(node_in);
  if (!node.is_object()) return nullptr;
  // Conditional branches (protocol types): follow the "then" whose "if" consts match.
  if (instance && instance->is_object() && node.contains("allOf")) {
    for (const auto& branch : node["allOf"]) {
      if (!branch.contains("if") || !branch.contains("then")) continue;
      if (branch_matches(branch, *instance)) {
        const nlohmann::json& then = resolve(branch["then"]);
        if (then.contains("properties") && then["properties"].contains(key))
          return &resolve(then["properties"][key]);
      }
    }
  }
  if (node.contains("properties") && node["properties"].contains(key))
    return &resolve(node["properties"][key]);
  if (node.contains("items") && !key.empty() && std::all_of(key.begin(), key.end(), ::isdigit))
    return &resolve(node["items"]);
  return nullptr;
}

const nlohmann::json* SchemaValidator::subschema(const nlohmann::json& doc,
                                                 const std::vector<std::string>& path) const {
  const nlohmann::json* node = &resolve(schema_doc_);
  const nlohmann::json* inst = &doc;
  for (const std::string& k : path) {
    node = child(*node, inst, k);
    if (!node) return nullptr;
    inst = inst ? at_path(*inst, {k}) : nullptr;
  }
  return node;
}

std::string SchemaValidator::describe_allowed(const nlohmann::json& s) {
  std::ostringstream out;
  if (s.contains("const")) return "exactly " + s["const"].dump();
  if (s.contains("enum")) {
    out << "one of";
    bool first = true;
    for (const auto& e : s["enum"]) {
      out << (first ? " " : ", ") << e.dump();
      first = false;
    }
    return out.str();
  }
  const std::string type = s.value("type", "");
  if (type == "number" || type == "integer") {
    out << type;
    const bool lo = s.contains("minimum") || s.contains("exclusiveMinimum");
    const bool hi = s.contains("maximum") || s.contains("exclusiveMaximum");
    if (lo || hi) out << ", ";
    if (s.contains("minimum")) out << number_text(s["minimum"]) << " <= ";
    if (s.contains("exclusiveMinimum")) out << number_text(s["exclusiveMinimum"]) << " < ";
    if (lo || hi) out << "value";
    if (s.contains("maximum")) out << " <= " << number_text(s["maximum"]);
    if (s.contains("exclusiveMaximum")) out << " < " << number_text(s["exclusiveMaximum"]);
  } else if (type == "array") {
    out << "array";
    if (s.contains("minItems") && s.contains("maxItems") && s["minItems"] == s["maxItems"])
      out << " of exactly " << s["minItems"] << " items";
    else {
      if (s.contains("minItems")) out << " of at least " << s["minItems"] << " items";
      if (s.contains("maxItems")) out << (s.contains("minItems") ? " and" : " of") << " at most " << s["maxItems"] << " items";
    }
    if (s.contains("items")) out << ", each " << describe_allowed(s["items"]);
  } else if (type == "object") {
    out << "object";
    if (s.contains("properties")) {
      out << " with keys";
      bool first = true;
      for (const auto& [k, v] : s["properties"].items()) {
        out << (first ? " " : ", ") << k;
        first = false;
      }
    }
  } else if (!type.empty()) {
    out << type;
  }
  if (s.contains("description")) out << " (" << s["description"].get<std::string>() << ")";
  return out.str();
}

void SchemaValidator::normalize_node(nlohmann::json& value, const nlohmann::json& node_in) const {
  const nlohmann::json& node = resolve(node_in);
  if (!node.is_object()) return;
  const std::string type = node.value("type", "");
  if (type == "integer" && value.is_number_float()) {
    const double d = value.get<double>();
    if (std::isfinite(d) && d == std::floor(d) && std::fabs(d) < 9.007199254740992e15)
      value = static_cast<std::int64_t>(d);
    return;
  }
  if (type == "number" && (value.is_number_integer() || value.is_number_unsigned())) {
    value = value.get<double>();
    return;
  }
  if (value.is_array()) {
    if (node.contains("items"))
      for (auto& v : value) normalize_node(v, node["items"]);
    return;
  }
  if (!value.is_object()) return;
  // Properties of this node and of the matching conditional branch.
  std::vector<const nlohmann::json*> property_sets;
  if (node.contains("properties")) property_sets.push_back(&node["properties"]);
  if (node.contains("allOf"))
    for (const auto& branch : node["allOf"]) {
      if (!branch.contains("if") || !branch.contains("then")) continue;
      const nlohmann::json& then = resolve(branch["then"]);
      if (branch_matches(branch, value) && then.contains("properties")) property_sets.push_back(&then["properties"]);
    }
  for (const nlohmann::json* props : property_sets)
    for (const auto& [k, sub] : props->items()) {
      const nlohmann::json& s = resolve(sub);
      if (value.contains(k))
        normalize_node(value[k], s);
      else if (s.contains("default")) {
        value[k] = s["default"];
        normalize_node(value[k], s);  // a default "10" of a number field is 10.0 like any other
      }
    }
}

void SchemaValidator::normalize(nlohmann::json& doc) const { normalize_node(doc, schema_doc_); }

void SchemaValidator::validate(const nlohmann::json& doc, const std::string& root) const {
  valijson::Validator validator;
  valijson::ValidationResults results;
  valijson::adapters::NlohmannJsonAdapter adapter(doc);
  if (validator.validate(impl_->schema, adapter, &results)) return;

  struct Problem {
    std::vector<std::string> path;
    std::string description;
  };
  std::vector<Problem> all;
  for (const auto& e : results) all.push_back({context_path(e.context), e.description});
  // Keep the leaves: a problem whose path is a strict prefix of another's only summarises it.
  std::vector<Problem> leaves;
  for (const Problem& p : all) {
    const bool summary = std::any_of(all.begin(), all.end(), [&](const Problem& q) {
      return q.path.size() > p.path.size() && std::equal(p.path.begin(), p.path.end(), q.path.begin());
    });
    const bool generic = p.description.rfind("Failed to validate", 0) == 0;
    if (!summary && !generic) leaves.push_back(p);
  }
  if (leaves.empty())
    for (const Problem& p : all)
      if (p.description.rfind("Failed to validate", 0) != 0) leaves.push_back(p);
  if (leaves.empty()) leaves = all;

  std::set<std::string> seen;
  std::ostringstream msg;
  msg << "invalid " << root << ":";
  for (const Problem& p : leaves) {
    std::vector<std::string> path = p.path;
    std::string what = p.description;
    // Missing required properties and unknown keys are about a child of the context.
    const std::string missing = "Missing required property '";
    if (what.rfind(missing, 0) == 0) {
      const std::string key = what.substr(missing.size(), what.find('\'', missing.size()) - missing.size());
      path.push_back(key);
      what = "missing (required)";
    }
    const nlohmann::json* value = at_path(doc, path);
    std::string line = join_path(root, path) + ": ";
    if (what.find("could not be validated") != std::string::npos && what.find("additionalProperties") != std::string::npos) {
      // Unknown keys: list them and the allowed ones.
      const nlohmann::json* node = subschema(doc, path);
      std::vector<std::string> unknown;
      if (value && value->is_object() && node) {
        for (const auto& [k, v] : value->items())
          if (!child(*node, value, k)) unknown.push_back(k);
      }
      if (!unknown.empty()) {
        line = "";
        for (const std::string& k : unknown) {
          std::vector<std::string> kp = path;
          kp.push_back(k);
          line += (line.empty() ? "" : "\n  ") + join_path(root, kp) + ": unknown key; allowed here: " +
                  (node ? describe_allowed(*node) : std::string("none"));
        }
        if (seen.insert(line).second) msg << "\n  " << line;
        continue;
      }
    }
    if (value && what != "missing (required)") line += "got " + value->dump() + "; ";
    line += what;
    if (const nlohmann::json* s = subschema(doc, path)) line += "; allowed: " + describe_allowed(*s);
    if (seen.insert(line).second) msg << "\n  " << line;
  }
  throw InputError(msg.str());
}

nlohmann::json parse_json_text(const std::string& text, const std::string& what) {
  try {
    return nlohmann::json::parse(text);
  } catch (const nlohmann::json::parse_error& e) {
    std::size_t line = 1, col = 1;
    for (std::size_t k = 0; k + 1 < e.byte && k < text.size(); ++k) {
      if (text[k] == '\n') {
        ++line;
        col = 1;
      } else {
        ++col;
      }
    }
    throw InputError(what + " is not valid JSON: line " + std::to_string(line) + ", column " +
                     std::to_string(col) + ": " + e.what());
  }
}

nlohmann::json read_json_file(const std::string& path, const std::string& what) {
  std::ifstream in(path);
  if (!in) throw InputError("cannot read " + what + " '" + path + "'");
  std::stringstream ss;
  ss << in.rdbuf();
  return parse_json_text(ss.str(), what + " '" + path + "'");
}

}  // namespace grains
