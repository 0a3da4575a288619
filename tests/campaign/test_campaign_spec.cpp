// Campaign files: expansion counts and order, job identity (1 vs 1.0, key order, explicit
// defaults, resources), extension, ranges, and errors that name the field.
#include <filesystem>
#include <set>
#include <tuple>

#include <gtest/gtest.h>

#include "campaign/campaign_spec.hpp"
#include "campaign/job_identity.hpp"
#include "campaign/scheduler.hpp"
#include "campaign_support.hpp"
#include "core/error.hpp"
#include "scene/scene.hpp"

namespace grains::campaign {
namespace {

using testing::tiny_campaign;
using testing::tiny_scene;

std::set<std::string> ids(const std::vector<Job>& jobs) {
  std::set<std::string> out;
  for (const Job& j : jobs) out.insert(j.id);
  return out;
}

std::string error_of(const nlohmann::json& doc) {
  try {
    (void)expand(parse_campaign(doc));
  } catch (const InputError& e) {
    return e.what();
  }
  return "";
}

TEST(CampaignSpec, ExpandsTheProductOfTheAxesTimesTheSeedsInSeedMajorOrder) {
  nlohmann::json doc = tiny_campaign("grid", 3);
  doc["axes"][1] = {{"path", "protocol.shear_rate"}, {"log_range", {{"start", 4e-4}, {"stop", 4e-2}, {"count", 3}}}};
  const CampaignSpec spec = parse_campaign(doc);
  EXPECT_EQ(spec.state_point_count(), 6u);
  const std::vector<Job> jobs = expand(spec);
  ASSERT_EQ(jobs.size(), 18u);
  EXPECT_EQ(ids(jobs).size(), 18u);
  std::map<std::string, std::set<std::uint64_t>> seeds_per_point;
  for (std::size_t k = 0; k < jobs.size(); ++k) {
    EXPECT_EQ(jobs[k].position, static_cast<long>(k));
    EXPECT_EQ(jobs[k].seed, static_cast<std::uint64_t>(1 + k / 6)) << "seeds are the outer loop of the run order";
    EXPECT_EQ(jobs[k].scene["particles"]["seed"], jobs[k].seed);
    EXPECT_EQ(jobs[k].id, job_id(jobs[k].scene));
    seeds_per_point[jobs[k].state_point_id].insert(jobs[k].seed);
  }
  EXPECT_EQ(seeds_per_point.size(), 6u);
  for (const auto& [sp, s] : seeds_per_point) EXPECT_EQ(s, (std::set<std::uint64_t>{1, 2, 3}));
  // The first state point is the first value of every axis; the last axis varies fastest.
  EXPECT_EQ(jobs[0].parameters["protocol.phi"], 0.56);
  EXPECT_EQ(jobs[0].parameters["protocol.shear_rate"], 0.0004);
  EXPECT_EQ(jobs[1].parameters["protocol.shear_rate"], 0.004);
  EXPECT_EQ(jobs[3].parameters["protocol.phi"], 0.58);
  EXPECT_FALSE(jobs[0].scene.contains("threads")) << "threads are a resource, not part of a job";
}

TEST(CampaignSpec, ZipGroupsVaryTogetherAndSeedListsAreUsedAsGiven) {
  nlohmann::json doc = tiny_campaign("zip");
  doc["axes"] = {{{"path", "protocol.phi"}, {"values", {0.56, 0.58}}},
                 {{"zip",
                   {{{"path", "protocol.shear_rate"}, {"values", {0.0004, 0.004, 0.04}}},
                    {{"path", "run.transient_strain"}, {"range", {{"start", 0.01}, {"stop", 0.03}, {"count", 3}}}}}}}};
  doc["seeds"] = {7, 11};
  const std::vector<Job> jobs = expand(parse_campaign(doc));
  ASSERT_EQ(jobs.size(), 2u * 3u * 2u);
  std::set<std::pair<double, double>> pairs;
  for (const Job& j : jobs) {
    EXPECT_TRUE(j.seed == 7 || j.seed == 11);
    pairs.emplace(j.scene["protocol"]["shear_rate"].get<double>(), j.scene["run"]["transient_strain"].get<double>());
  }
  EXPECT_EQ(pairs, (std::set<std::pair<double, double>>{{0.0004, 0.01}, {0.004, 0.02}, {0.04, 0.03}}));
}

TEST(CampaignSpec, JobIdsIgnoreNumberFormKeyOrderAndExplicitDefaults) {
  const nlohmann::json a = tiny_campaign("same");
  // The same campaign written differently: integers where the schema says number and the
  // reverse, keys in another order, defaults spelled out.
  const nlohmann::json b = nlohmann::json::parse(R"({
    "seeds": 2.0, "name": "same",
    "resources": {"threads_per_job": 1, "concurrent_jobs": 2},
    "axes": [{"values": [0.56, 0.58], "path": "protocol.phi"}, {"values": [0.005, 0.01], "path": "protocol.shear_rate"}],
    "base_scene": {
      "run": {"sample_every_strain": 0.005, "measure_strain": 0.05, "transient_strain": 0.02, "dt": 0.1,
              "skin": 0.3, "progress_every_seconds": 10},
      "protocol": {"shear_rate": 0.01, "phi": 0.58, "type": "fixed_volume"},
      "contact": {"restitution": 0.5, "friction": 0.5, "stiffness": 1, "tangential_stiffness_ratio": 0.2857142857142857},
      "particles": {"seed": 1.0, "preparation": {"relax_steps": 200.0, "grow_steps": 500, "initial_phi": 0.05},
                    "number_fractions": [0.5, 0.5], "radii": [1, 1.4], "count": 100.0, "density": 1}
    }})");
  const std::vector<Job> ja = expand(parse_campaign(a)), jb = expand(parse_campaign(b));
  ASSERT_EQ(ja.size(), 8u);
  ASSERT_EQ(jb.size(), 8u);
  for (std::size_t k = 0; k < ja.size(); ++k) {
    EXPECT_EQ(ja[k].id, jb[k].id) << ja[k].scene.dump() << "\n" << jb[k].scene.dump();
    EXPECT_EQ(ja[k].state_point_id, jb[k].state_point_id);
  }
  // Resources never make new jobs; physics does.
  nlohmann::json c = a;
  c["resources"]["threads_per_job"] = 2;
  c["resources"]["concurrent_jobs"] = 1;
  c["base_scene"]["threads"] = 4;
  c["base_scene"]["run"]["progress_every_seconds"] = 1;
  EXPECT_EQ(ids(expand(parse_campaign(c))), ids(ja));
  nlohmann::json d = a;
  d["base_scene"]["contact"]["friction"] = 0.4;
  for (const std::string& id : ids(expand(parse_campaign(d)))) EXPECT_EQ(ids(ja).count(id), 0u);
}

TEST(CampaignSpec, OmittedAndExplicitTypedDefaultsHashTheSame) {
  // box.aspect defaults to [1, 1, 1] (integers in the schema) and is a number array.
  nlohmann::json a = tiny_campaign("aspect"), b = a;
  a["base_scene"]["box"] = nlohmann::json::object();
  b["base_scene"]["box"] = {{"aspect", {1.0, 1.0, 1.0}}};
  EXPECT_EQ(ids(expand(parse_campaign(a))), ids(expand(parse_campaign(b))));
}

TEST(CampaignSpec, AnOmittedTimeStepIsTheChosenOneInTheJobsIdentity) {
  // Without run.dt the job's scene carries the engine's chosen dt, so its identity says which dt
  // it runs at; a chosen and an equal given dt are the same job, another dt is another job.
  nlohmann::json chosen = tiny_campaign("dt");
  chosen["base_scene"]["run"].erase("dt");
  const std::vector<Job> jc = expand(parse_campaign(chosen));
  const double dt = jc.at(0).scene["run"]["dt"].get<double>();
  EXPECT_NEAR(dt, contact_time_step_limits(1.0, 1.0, 1.0, 0.5, 2.0 / 7.0).contact_time / kStepsPerContact, 1e-3 * dt);
  EXPECT_TRUE(jc.at(0).scene["run"].contains("dt_rule"));
  nlohmann::json given = tiny_campaign("dt");
  given["base_scene"]["run"]["dt"] = dt;
  EXPECT_EQ(ids(expand(parse_campaign(given))), ids(jc));
  given["base_scene"]["run"]["dt"] = 0.01;
  for (const std::string& id : ids(expand(parse_campaign(given)))) EXPECT_EQ(ids(jc).count(id), 0u);
}

TEST(CampaignSpec, ValuesThatAreTheSameNumberAreOneJobAndRejected) {
  nlohmann::json doc = tiny_campaign("dup");
  doc["axes"] = {{{"path", "contact.stiffness"}, {"values", {1, 1.0}}}};
  const std::string e = error_of(doc);
  EXPECT_NE(e.find("campaign.axes[0].values"), std::string::npos) << e;
  EXPECT_NE(e.find("same scene"), std::string::npos) << e;
}

TEST(CampaignSpec, ExtendingAnAxisOrTheSeedsKeepsEveryExistingJob) {
  const std::set<std::string> before = ids(expand(parse_campaign(tiny_campaign("ext", 2, 0.05, {0.005, 0.01}))));
  const std::set<std::string> after = ids(expand(parse_campaign(tiny_campaign("ext", 3, 0.05, {0.005, 0.01, 0.02}))));
  EXPECT_EQ(before.size(), 8u);
  EXPECT_EQ(after.size(), 18u);
  for (const std::string& id : before) EXPECT_EQ(after.count(id), 1u) << id;
}

TEST(CampaignSpec, GeneratedRangesReadLikeTypedNumbers) {
  nlohmann::json a = tiny_campaign("range"), b = a;
  a["axes"][1] = {{"path", "protocol.shear_rate"}, {"log_range", {{"start", 4e-5}, {"stop", 4e-2}, {"count", 4}}}};
  b["axes"][1] = {{"path", "protocol.shear_rate"}, {"values", {0.00004, 0.0004, 0.004, 0.04}}};
  const CampaignSpec spec = parse_campaign(a);
  const auto& v = spec.groups[1].axes[0].values;
  ASSERT_EQ(v.size(), 4u);
  EXPECT_EQ(v[1].get<double>(), 0.0004);
  EXPECT_EQ(v[2].get<double>(), 0.004);
  EXPECT_EQ(ids(expand(spec)), ids(expand(parse_campaign(b))));
  nlohmann::json c = tiny_campaign("lin");
  c["axes"][0] = {{"path", "protocol.phi"}, {"range", {{"start", 0.5}, {"stop", 0.6}, {"count", 3}}}};
  const CampaignSpec linear = parse_campaign(c);
  const auto& w = linear.groups[0].axes[0].values;
  EXPECT_EQ(w[0].get<double>(), 0.5);
  EXPECT_EQ(w[1].get<double>(), 0.55);
  EXPECT_EQ(w[2].get<double>(), 0.6);
}

struct BadCampaign {
  const char* what;
  std::function<void(nlohmann::json&)> edit;
  std::vector<std::string> expected;  // substrings of the message
};

TEST(CampaignSpec, ErrorsNameTheField) {
  const std::vector<BadCampaign> cases = {
      {"no name", [](nlohmann::json& d) { d.erase("name"); }, {"campaign.name", "missing"}},
      {"name with a slash", [](nlohmann::json& d) { d["name"] = "a/b"; }, {"campaign.name"}},
      {"unknown key", [](nlohmann::json& d) { d["sedes"] = 3; }, {"campaign.sedes", "unknown key"}},
      {"seeds not a count", [](nlohmann::json& d) { d["seeds"] = "many"; }, {"campaign.seeds", "allowed"}},
      {"zero seeds", [](nlohmann::json& d) { d["seeds"] = 0; }, {"campaign.seeds"}},
      {"threads 0", [](nlohmann::json& d) { d["resources"]["threads_per_job"] = 0; }, {"campaign.resources.threads_per_job", "1 <= value"}},
      {"values and range", [](nlohmann::json& d) { d["axes"][0]["range"] = {{"start", 0.5}, {"stop", 0.6}, {"count", 2}}; },
       {"campaign.axes[0]", "exactly one of values, range, log_range"}},
      {"no values", [](nlohmann::json& d) { d["axes"][0].erase("values"); }, {"campaign.axes[0]", "exactly one of"}},
      {"no path", [](nlohmann::json& d) { d["axes"][0].erase("path"); }, {"campaign.axes[0].path", "missing"}},
      {"seed as an axis", [](nlohmann::json& d) { d["axes"][0]["path"] = "particles.seed"; }, {"campaign.axes[0].path", "campaign.seeds"}},
      {"log range from 0", [](nlohmann::json& d) { d["axes"][1] = {{"path", "protocol.shear_rate"}, {"log_range", {{"start", 0}, {"stop", 1e-2}, {"count", 3}}}}; },
       {"campaign.axes[1].log_range.start"}},
      {"zip of unequal lengths",
       [](nlohmann::json& d) {
         d["axes"][1] = {{"zip", {{{"path", "protocol.shear_rate"}, {"values", {0.01, 0.02}}}, {{"path", "run.dt"}, {"values", nlohmann::json::array({0.1})}}}}};
       },
       {"campaign.axes[1].zip[1]", "same number of values"}},
      {"the same path twice", [](nlohmann::json& d) { d["axes"][1]["path"] = "protocol.phi"; }, {"campaign.axes[1].path", "already an axis"}},
      {"a grid point outside the scene's range", [](nlohmann::json& d) { d["axes"][0]["values"] = {0.58, 0.9}; },
       {"campaign.axes[0].values[1]", "protocol.phi = 0.9", "scene.protocol.phi", "0.74"}},
      {"a misspelt scene field", [](nlohmann::json& d) { d["axes"][1]["path"] = "protocol.shear_rat"; },
       {"campaign.axes[1]", "shear_rat", "unknown key"}},
      {"a path through a number", [](nlohmann::json& d) { d["axes"][1]["path"] = "protocol.phi.low"; }, {"campaign.axes[1].path", "not an object"}},
      {"run policy out of range", [](nlohmann::json& d) { d["run"] = {{"measure_strain", -1}}; }, {"campaign.run.measure_strain"}},
      {"base scene with a bad field", [](nlohmann::json& d) { d["base_scene"]["contact"]["friction"] = -1; },
       {"campaign.base_scene", "scene.contact.friction"}},
      {"base scene file missing", [](nlohmann::json& d) { d["base_scene"] = "no/such/scene.json"; }, {"campaign.base_scene", "cannot read"}},
  };
  for (const BadCampaign& c : cases) {
    nlohmann::json doc = tiny_campaign("bad");
    c.edit(doc);
    const std::string e = error_of(doc);
    ASSERT_FALSE(e.empty()) << c.what << ": accepted";
    for (const std::string& s : c.expected) EXPECT_NE(e.find(s), std::string::npos) << c.what << ": " << e;
  }
}

TEST(CampaignSpec, BaseSceneFileIsReadRelativeToTheCampaignFile) {
  testing::ScratchDir dir("spec");
  std::filesystem::create_directories(dir.path("scenes"));
  testing::write_json(dir.path("scenes/base.json"), tiny_scene());
  nlohmann::json doc = tiny_campaign("file");
  doc["base_scene"] = "scenes/base.json";
  testing::write_json(dir.path("c.json"), doc);
  const CampaignSpec spec = load_campaign_file(dir.path("c.json"));
  EXPECT_EQ(spec.document["base_scene"], tiny_scene()) << "the store keeps the scene itself";
  EXPECT_EQ(ids(expand(spec)), ids(expand(parse_campaign(tiny_campaign("file")))));
  EXPECT_EQ(spec.database_path(), "results/file.sqlite");
}

TEST(CampaignSpec, TheShippedCampaignAndTheGuidesExampleAreValid) {
  const CampaignSpec shipped = load_campaign_file(std::string(GRAINS_SOURCE_DIR) + "/campaigns/default.json");
  EXPECT_EQ(shipped.name, "default");
  EXPECT_EQ(expand(shipped).size(), shipped.job_count());
  EXPECT_EQ(shipped.job_count(), 12u);
  const std::string guide = testing::read_text(std::string(GRAINS_SOURCE_DIR) + "/docs/campaign.md");
  const std::size_t start = guide.find("```json\n");
  ASSERT_NE(start, std::string::npos);
  const std::size_t end = guide.find("```", start + 8);
  const CampaignSpec example = parse_campaign(nlohmann::json::parse(guide.substr(start + 8, end - start - 8)));
  EXPECT_EQ(expand(example).size(), 3u * 5u * 30u);
}

TEST(CampaignSpec, EveryShippedCampaignIsValid) {
  std::size_t n = 0;
  for (const auto& e : std::filesystem::directory_iterator(std::string(GRAINS_SOURCE_DIR) + "/campaigns")) {
    if (e.path().extension() != ".json") continue;
    SCOPED_TRACE(e.path().string());
    const CampaignSpec spec = load_campaign_file(e.path().string());
    EXPECT_EQ(spec.name + ".json", e.path().filename().string()) << "a campaign file is named after its campaign";
    EXPECT_EQ(ids(expand(spec)).size(), spec.job_count()) << "every job distinct";
    ++n;
  }
  EXPECT_GE(n, 5u);
}

TEST(CampaignSpec, TheDecisiveSubsetsOfFig1RunTheirCampaignsJobs) {
  // campaigns/fig1_decisive.json and fig1_fixed_volume_decisive.json give the points that decide a
  // statement of the paper their realisations before the rest of their campaign (results/README.md):
  // their jobs must be that campaign's jobs, the same ids, or their results would not count for it.
  const std::string dir = std::string(GRAINS_SOURCE_DIR) + "/campaigns/";
  for (const auto& [whole, part, jobs] : {std::tuple<std::string, std::string, std::size_t>{"fig1", "fig1_decisive", 55},
                                          {"fig1_fixed_volume", "fig1_fixed_volume_decisive", 35}}) {
    SCOPED_TRACE(part);
    const CampaignSpec all_spec = load_campaign_file(dir + whole + ".json");
    const CampaignSpec part_spec = load_campaign_file(dir + part + ".json");
    const std::set<std::string> all = ids(expand(all_spec)), subset = ids(expand(part_spec));
    EXPECT_EQ(subset.size(), jobs);
    for (const std::string& id : subset) EXPECT_TRUE(all.count(id)) << part << " job " << id << " is not a " << whole << " job";
    EXPECT_EQ(part_spec.database_path(), all_spec.database_path()) << "the same store";
  }
}

TEST(CampaignSpec, ConcurrentJobsTimesThreadsMustFitTheCores) {
  nlohmann::json doc = tiny_campaign("cores");
  doc["resources"] = {{"concurrent_jobs", 4}, {"threads_per_job", 1}};
  const CampaignSpec spec = parse_campaign(doc);
  try {
    (void)scheduler_options(spec, {}, 2);
    FAIL() << "4 jobs on 2 cores accepted";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("campaign.resources.concurrent_jobs"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("<= 2"), std::string::npos) << e.what();
  }
  ResourceOverrides ov;
  ov.concurrent_jobs = 1;
  ov.threads_per_job = 3;
  EXPECT_THROW((void)scheduler_options(spec, ov, 2), InputError);
  ov.threads_per_job = 2;
  EXPECT_EQ(scheduler_options(spec, ov, 2).concurrent_jobs, 1);
  nlohmann::json auto_doc = tiny_campaign("auto");
  auto_doc.erase("resources");
  const SchedulerOptions o = scheduler_options(parse_campaign(auto_doc), {}, 8);
  EXPECT_EQ(o.concurrent_jobs, 8) << "default: cores / threads";
  EXPECT_EQ(o.threads_per_job, 1);
  EXPECT_EQ(o.max_attempts, 3);
}

}  // namespace
}  // namespace grains::campaign
