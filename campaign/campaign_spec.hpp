#pragma once
// A campaign file (schemas/campaign.schema.json) and its expansion into jobs: the base scene
// with each combination of axis values (the product of the axes, zip groups varying
// together) times the seeds, each one complete, normalised scene whose hash is the job id.
#include <cstdint>
#include <functional>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

namespace grains::campaign {

struct Axis {
  std::string path;                   // dotted scene path ("protocol.shear_rate")
  std::string name;                   // column name in queries (default: last segment of path)
  std::vector<nlohmann::json> values;
  std::string field;                  // where it is in the campaign, for messages ("campaign.axes[1]")
};

// One axis on its own, or a zip group whose axes have the same number of values.
struct AxisGroup {
  std::vector<Axis> axes;
  std::string field;
  std::size_t size() const { return axes.empty() ? 0 : axes.front().values.size(); }
};

struct Resources {
  int threads_per_job = 1;
  int concurrent_jobs = 0;  // 0: cores / threads_per_job
  int max_attempts = 3;
  double checkpoint_minutes = 5;
};

struct CampaignSpec {
  std::string name, description;
  nlohmann::json base_scene;    // the scene object (a base_scene file already read)
  std::vector<AxisGroup> groups;
  std::vector<std::uint64_t> seeds;
  nlohmann::json run = nlohmann::json::object();  // written into every scene's "run"
  Resources resources;
  std::string store_path;       // "" = results/<name>.sqlite
  std::string timeseries = "measured";  // measured | all | none
  nlohmann::json document;      // the normalised campaign, base_scene inlined: what the store keeps

  std::string database_path() const;  // store_path or results/<name>.sqlite
  std::vector<const Axis*> axes() const;
  std::size_t state_point_count() const;
  std::size_t job_count() const { return state_point_count() * seeds.size(); }
};

struct Job {
  std::string id;               // job_id(scene)
  std::string state_point_id;   // state_point_id(scene)
  std::uint64_t seed = 0;
  long position = 0;            // run order: seed-major, so every state point gets a first realisation early
  nlohmann::json scene;         // identity_scene: normalised, without resource fields
  nlohmann::json parameters;    // {axis path: value} of this job's grid point (seed excluded)
};

// Validates against campaign.schema.json and the rules the schema cannot say (exactly one of
// values/range/log_range, zip lengths, unique paths and names). base_dir: where a base_scene
// file name is looked up. Throws InputError naming the field.
CampaignSpec parse_campaign(const nlohmann::json& doc, const std::string& base_dir = ".");
CampaignSpec load_campaign_file(const std::string& path);

// Every job, in run order. Every state point is checked with load_scene first; a bad grid
// point throws InputError naming the axis and value.
std::vector<Job> expand(const CampaignSpec& spec);
// The same jobs, in the same order, one at a time (memory: one scene per state point).
void for_each_job(const CampaignSpec& spec, const std::function<void(Job&&)>& visit);

// SchemaValidator::normalize until every number has its schema type and every default of the
// objects present is explicit (what a job's identity is computed from).
void normalize_scene(nlohmann::json& scene);

// The scene file a job runs: its identity scene plus the resource fields, fully normalised.
nlohmann::json runnable_scene(const nlohmann::json& identity_scene, int threads);

// Sets a dotted path in a JSON object (creating objects on the way; numeric segments index
// arrays). Throws InputError naming `field` when the path goes through a non-object.
void set_path(nlohmann::json& doc, const std::string& path, const nlohmann::json& value, const std::string& field);
const nlohmann::json* find_path(const nlohmann::json& doc, const std::string& path);

}  // namespace grains::campaign
