// grains analyse and grains plot end to end: a store filled with synthetic results of known
// laws (a smooth phi(gdot, Sigma_yy), a bistable and a unimodal fixed-volume series), a tiny
// real campaign whose scene asks for profiles (stored in the profiles table), the figures
// (PNG and SVG through gnuplot), and clear errors for bad input.
#include <gtest/gtest.h>

#include <cmath>
#include <set>
#include <sstream>

#include "analysis/dataset.hpp"
#include "campaign/campaign_spec.hpp"
#include "campaign/job_outputs.hpp"
#include "campaign/store.hpp"
#include "campaign/text_table.hpp"
#include "core/random.hpp"
#include "tests/campaign/campaign_support.hpp"

using namespace grains::campaign;
using namespace grains::campaign::testing;

namespace {

// The synthetic material: phi = 0.6 - 0.012 ln(gdot/1e-3) + 0.008 ln(Sigma/1e-3), mu = 0.3 + 0.1 I^0.5.
double model_phi(double g, double s) { return 0.60 - 0.012 * std::log(g / 1e-3) + 0.008 * std::log(s / 1e-3); }
double model_mu(double g, double s) { return 0.3 + 0.1 * std::sqrt(g / std::sqrt(s)); }

nlohmann::json base_scene(const nlohmann::json& protocol) {
  return {{"particles", {{"count", 1000}, {"radii", {1.0, 1.4}}, {"number_fractions", {0.5, 0.5}}, {"seed", 1}}},
          {"contact", {{"stiffness", 1.0}, {"friction", 0.5}, {"restitution", 0.5}}},
          {"protocol", protocol},
          {"run", {{"dt", 0.02}, {"transient_strain", 1.0}, {"measure_strain", 4.0}, {"sample_every_strain", 0.01}}}};
}

nlohmann::json quantity(double mean, double stderr_) {
  return {{"mean", mean}, {"stderr", stderr_}, {"effective_samples", 50.0}, {"correlation_strain", 0.05}, {"converged", true}};
}

// Registers the campaign given as JSON with the store; its jobs.
std::vector<Job> register_jobs(Store& store, const nlohmann::json& campaign) {
  const CampaignSpec spec = parse_campaign(campaign);
  std::vector<Job> jobs = expand(spec);
  store.register_campaign(spec, jobs);
  return jobs;
}

// Stores a finished job with the given results and a time series of sigma_xy.
void finish(Store& store, const Job& job, double sigma_xy, double sigma_yy, double phi, double rate,
            const std::vector<double>& series, double viscosity = 0) {
  const ProcessIdentity me = this_process();
  const auto claimed = store.claim(job.id, me, 3, false);
  ASSERT_TRUE(claimed);
  nlohmann::json summary = {{"outcome", "completed"}, {"n_particles", 1000}, {"scene", job.scene}};
  summary["sigma_xy"] = quantity(sigma_xy, 0.01 * sigma_xy);
  summary["sigma_yy"] = quantity(sigma_yy, 0.01 * sigma_yy);
  summary["mu"] = quantity(sigma_xy / sigma_yy, 0.01 * sigma_xy / sigma_yy);
  summary["phi"] = quantity(phi, 2e-4);
  summary["shear_rate"] = quantity(rate, 0.0);
  summary["inertial_number"] = quantity(rate / std::sqrt(sigma_yy), 0.005 * rate / std::sqrt(sigma_yy));
  summary["z"] = quantity(4.0, 0.01);
  // A wet run reports its viscous number J = eta gdot / Sigma_yy and Stokes number gdot / eta.
  if (viscosity > 0) {
    summary["viscous_number"] = quantity(viscosity * rate / sigma_yy, 0.01 * viscosity * rate / sigma_yy);
    summary["stokes_number"] = quantity(rate / viscosity, 0.0);
  }
  Timeseries ts;
  ts.columns = {"step", "strain", "measured", "sigma_xy", "sigma_yy", "shear_rate"};
  for (std::size_t k = 0; k < series.size(); ++k)
    ts.rows.push_back({std::to_string(k), std::to_string(0.01 * k), "1", std::to_string(series[k]),
                       std::to_string(sigma_yy), std::to_string(rate)});
  ASSERT_TRUE(store.finish_done(*claimed, me, summary, ts, "measured"));
}

std::vector<double> noisy(std::size_t n, double mean, double sd, std::uint64_t seed, double lo = NAN, double dwell = 0) {
  grains::Random rng(seed);
  std::vector<double> x(n);
  bool up = true;
  for (double& v : x) {
    if (dwell > 0 && rng.uniform() < 1 / dwell) up = !up;
    const double z = rng.uniform() + rng.uniform() + rng.uniform() + rng.uniform() - 2.0;  // ~ sd 0.58
    v = (dwell > 0 && !up ? lo : mean) + sd * z / 0.577;
  }
  return x;
}

// Synthetic store: fixed Sigma_yy grid 3 x 5 (2 seeds), direct fixed-volume points on the
// model's phi = 0.6 curve, one bistable and one unimodal fixed-volume point.
std::string synthetic_store(const ScratchDir& dir) {
  const std::string path = dir.path("synthetic.sqlite");
  Store store(path, Store::Access::Write);
  const nlohmann::json fns = {{"name", "fns"},
                              {"base_scene", base_scene({{"type", "fixed_normal_stress"}, {"sigma_yy", 1e-3}, {"shear_rate", 1e-3}})},
                              {"axes", {{{"path", "protocol.sigma_yy"}, {"values", {1e-3, 2e-3, 4e-3}}},
                                        {{"path", "protocol.shear_rate"}, {"values", {1e-4, 3.16e-4, 1e-3, 3.16e-3, 1e-2}}}}},
                              {"seeds", 2}};
  const std::vector<Job> ja = register_jobs(store, fns);
  for (const Job& j : ja) {
    const double s = j.scene["protocol"]["sigma_yy"].get<double>(), g = j.scene["protocol"]["shear_rate"].get<double>();
    const double wobble = j.seed == 1 ? 1.0005 : 0.9995;
    finish(store, j, model_mu(g, s) * s * wobble, s, model_phi(g, s) * wobble, g, noisy(200, model_mu(g, s) * s, 0.05 * s, j.seed));
  }
  // Direct fixed-volume runs at phi = 0.6: the model gives Sigma_yy = 1e-3 (gdot/1e-3)^1.5.
  const nlohmann::json fv = {{"name", "fv"},
                             {"base_scene", base_scene({{"type", "fixed_volume"}, {"phi", 0.6}, {"shear_rate", 1e-3}})},
                             {"axes", {{{"zip", {{{"path", "protocol.phi"}, {"values", {0.6, 0.6, 0.592, 0.5925}}},
                                                 {{"path", "protocol.shear_rate"}, {"values", {1.5e-3, 2.2e-3, 1e-4, 1e-4}}}}}}}},
                             {"seeds", 1}};
  const std::vector<Job> jb = register_jobs(store, fv);
  for (const Job& j : jb) {
    const double phi = j.scene["protocol"]["phi"].get<double>(), g = j.scene["protocol"]["shear_rate"].get<double>();
    if (phi == 0.6) {
      const double s = 1e-3 * std::pow(g / 1e-3, 1.5);
      finish(store, j, model_mu(g, s) * s, s, phi, g, noisy(300, model_mu(g, s) * s, 0.05 * s, 7));
    } else if (phi == 0.592) {  // bistable: switching between 2e-5 and 2e-4
      finish(store, j, 1.1e-4, 3e-4, phi, g, noisy(3000, 2e-4, 2e-5, 11, 2e-5, 150));
    } else {  // unimodal
      finish(store, j, 1e-4, 3e-4, phi, g, noisy(3000, 1e-4, 2e-5, 12));
    }
  }
  return path;
}

// A wet campaign (squeeze lubrication, eta = 0.1) at fixed Sigma_yy, 2 x 6 (one seed):
// mu = 0.3 + 0.05 ln^2(J / 0.01), a minimum at J = 0.01; phi falls with J.
const double kEta = 0.1;
double wet_mu(double J) { return 0.3 + 0.05 * std::pow(std::log(J / 0.01), 2); }
double wet_phi(double J, double s) { return 0.58 - 0.01 * std::log(J / 0.01) + 0.005 * std::log(s / 1e-2); }

std::string synthetic_wet_store(const ScratchDir& dir) {
  const std::string path = dir.path("wet.sqlite");
  Store store(path, Store::Access::Write);
  nlohmann::json scene = base_scene({{"type", "fixed_normal_stress"}, {"sigma_yy", 1e-2}, {"shear_rate", 1e-3}});
  scene["lubrication"] = {{"viscosity", kEta}};
  const nlohmann::json wet = {{"name", "wet"},
                              {"base_scene", scene},
                              {"axes", {{{"path", "protocol.sigma_yy"}, {"values", {1e-2, 2e-2}}},
                                        {{"path", "protocol.shear_rate"}, {"values", {1e-4, 3e-4, 1e-3, 3e-3, 1e-2, 3e-2}}}}},
                              {"seeds", 1}};
  const std::vector<Job> ja = register_jobs(store, wet);
  for (const Job& j : ja) {
    const double s = j.scene["protocol"]["sigma_yy"].get<double>(), g = j.scene["protocol"]["shear_rate"].get<double>();
    const double J = kEta * g / s;
    finish(store, j, wet_mu(J) * s, s, wet_phi(J, s), g, noisy(200, wet_mu(J) * s, 0.01 * s, 3), kEta);
  }
  return path;
}

int cli(const ScratchDir& dir, const std::vector<std::string>& args, std::string* out, std::string* err = nullptr) {
  return run_grains(args, dir.path("cmd"), out, err);
}

bool is_png(const std::string& path) {
  const std::string s = read_text(path);
  return s.size() > 1000 && s.compare(0, 8, "\x89PNG\r\n\x1a\n") == 0;
}

bool have_gnuplot() { return std::system("command -v gnuplot > /dev/null 2>&1") == 0; }

}  // namespace

TEST(AnalysisCli, BistabilityFindsTheBistablePointAndOnlyIt) {
  ScratchDir dir("analysis");
  const std::string db = synthetic_store(dir);
  std::string out, err;
  ASSERT_EQ(cli(dir, {"analyse", db, "--what", "bistability", "--format", "json"}, &out, &err), 0) << err;
  const nlohmann::json j = nlohmann::json::parse(out);
  const auto& rows = j["bistability"]["rows"];
  ASSERT_EQ(rows.size(), 4u);  // the fixed-volume state points
  int bistable = 0;
  for (const auto& r : rows) {
    const double phi = r["phi"].get<double>();
    if (phi == 0.592) {
      EXPECT_EQ(r["components"], 2);
      EXPECT_NEAR(r["peak_low"].get<double>(), 2e-5, 5e-6);
      EXPECT_NEAR(r["peak_high"].get<double>(), 2e-4, 1e-5);
      EXPECT_GT(r["peak_high_stderr"].get<double>(), 0);
      ++bistable;
    } else {
      EXPECT_TRUE(r["peak_high"].is_null()) << r.dump();
    }
  }
  EXPECT_EQ(bistable, 1);
  // Its one realisation's visits to the two states, and no other point's.
  const auto& visits = j["state_visits"]["rows"];
  ASSERT_EQ(visits.size(), 1u) << j["state_visits"].dump();
  EXPECT_EQ(visits[0]["phi"].get<double>(), 0.592);
  EXPECT_EQ(visits[0]["seed"].get<double>(), 1);
  EXPECT_EQ(visits[0]["samples"].get<double>(), 3000);
  EXPECT_GT(visits[0]["switches"].get<double>(), 8);  // ~ 3000 / 150 flips
  EXPECT_GT(visits[0]["low_fraction"].get<double>(), 0.2);
  EXPECT_LT(visits[0]["low_fraction"].get<double>(), 0.8);
  EXPECT_EQ(visits[0]["one_way_early"].get<double>(), 0);
  // Nothing opens in the start-up transient here, so --drop-start-up drops nothing and says so.
  ASSERT_EQ(cli(dir, {"analyse", db, "--what", "bistability", "--drop-start-up", "--format", "json"}, &out, &err), 0) << err;
  const nlohmann::json dropped = nlohmann::json::parse(out);
  EXPECT_NE(dropped["bistability"]["notes"].dump().find("no realisation was one_way_early"), std::string::npos);
  EXPECT_EQ(dropped["bistability"]["rows"], rows);
  // The table form names the criterion and prints errors.
  ASSERT_EQ(cli(dir, {"analyse", db, "--what", "bistability"}, &out), 0);
  EXPECT_NE(out.find("bic"), std::string::npos);
  EXPECT_NE(out.find("±"), std::string::npos);
}

TEST(AnalysisCli, StatePointsWhoseSeriesWereNotKeptAreLeftOutAndNamed) {
  // A packed store keeps time series only where a figure reads them (scripts/fig1.sh): the
  // bistability analysis and its figures use the points that have them and name the others.
  ScratchDir dir("analysis");
  const std::string db = synthetic_store(dir);
  {
    Store store(db, Store::Access::Write);
    store.db().exec("DELETE FROM timeseries WHERE job_id IN (SELECT j.job_id FROM jobs j JOIN state_points sp USING "
                    "(state_point_id) WHERE json_extract(sp.scene, '$.protocol.phi') = 0.6)");
  }
  std::string out, err;
  ASSERT_EQ(cli(dir, {"analyse", db, "--what", "bistability", "--format", "json"}, &out, &err), 0) << err;
  const nlohmann::json j = nlohmann::json::parse(out);
  const auto& rows = j["bistability"]["rows"];
  ASSERT_EQ(rows.size(), 2u);  // phi = 0.592 and 0.5925 at 1e-4 keep theirs
  for (const auto& r : rows) EXPECT_NE(r["phi"].get<double>(), 0.6);
  EXPECT_NE(j["bistability"].dump().find("2 state point(s) left out: the store kept no time series"), std::string::npos)
      << j["bistability"].dump();
  if (!have_gnuplot()) return;
  ASSERT_EQ(cli(dir, {"plot", db, "--figure", "histograms", "--shear-rate", "1e-4", "--out", dir.path("h.png")}, &out, &err), 0)
      << err;
  EXPECT_TRUE(is_png(dir.path("h.png")));
  EXPECT_EQ(cli(dir, {"plot", db, "--figure", "timeseries", "--phi", "0.6", "--out", dir.path("t.png")}, &out, &err), 2);
  EXPECT_NE(err.find("kept no measured time series"), std::string::npos) << err;
}

TEST(AnalysisCli, FlowExponentsOfTheDirectFixedVolumeRuns) {
  // The synthetic direct runs at phi = 0.6 follow Sigma_yy = 1e-3 (gdot/1e-3)^1.5.
  ScratchDir dir("analysis");
  const std::string db = synthetic_store(dir);
  std::string out, err;
  ASSERT_EQ(cli(dir, {"analyse", db, "--what", "flow", "--format", "json"}, &out, &err), 0) << err;
  const nlohmann::json rows = nlohmann::json::parse(out)["flow_exponents"]["rows"];
  int found = 0;
  for (const auto& r : rows)
    if (r["phi"] == 0.6 && r["quantity"] == "sigma_yy") {
      EXPECT_EQ(r["kind"], "local");
      EXPECT_NEAR(r["exponent"].get<double>(), 1.5, 1e-6);
      ++found;
    }
  EXPECT_EQ(found, 1);
  EXPECT_EQ(cli(dir, {"analyse", db, "--what", "flow", "--fit-max-rate", "0"}, &out, &err), 2);
  EXPECT_NE(err.find("--fit-max-rate"), std::string::npos) << err;
}

TEST(AnalysisCli, JobsThatMissedTheirSetPointOrDriftAreLeftOutAndListed) {
  // Issue 15's rule: off by more than 1 % AND more than 2 standard errors, or drifting in a curve
  // quantity, and the job is not part of the curves (unless --keep-unheld).
  ScratchDir dir("analysis");
  const std::string db = dir.path("held.sqlite");
  std::vector<Job> jobs;
  {
    Store store(db, Store::Access::Write);
    jobs = register_jobs(store, {{"name", "fns"},
                                 {"base_scene", base_scene({{"type", "fixed_normal_stress"}, {"sigma_yy", 1e-3}, {"shear_rate", 1e-3}})},
                                 {"axes", {{{"path", "protocol.sigma_yy"}, {"values", {1e-3, 2e-3}}}}},
                                 {"seeds", 3}});
    const ProcessIdentity me = this_process();
    for (const Job& j : jobs) {
      const double sp = j.scene["protocol"]["sigma_yy"].get<double>();
      double mean = sp * 1.004, se = 0.01 * sp;  // held: 0.4 % off
      nlohmann::json drifting = nlohmann::json::array();
      if (sp == 1e-3 && j.seed == 2) mean = sp * 1.05, se = 0.01 * sp, drifting = {"mu"};  // 5 % and 5 sigma: not held
      if (sp == 1e-3 && j.seed == 3) mean = sp * 1.05, se = 0.04 * sp;  // 5 % but 1.25 sigma: held
      if (sp == 2e-3 && j.seed == 2) drifting = {"phi"};                 // a curve quantity drifts: not held
      if (sp == 2e-3 && j.seed == 3) drifting = {"kinetic_energy"};      // not a curve quantity: held
      const auto claimed = store.claim(j.id, me, 3, false);
      ASSERT_TRUE(claimed);
      nlohmann::json summary = {{"outcome", "completed"}, {"n_particles", 1000}, {"scene", j.scene}, {"drifting", drifting}};
      summary["sigma_yy"] = quantity(mean, se);
      summary["sigma_xy"] = quantity(0.3 * mean, 0.003 * mean);
      summary["mu"] = quantity(0.3, 0.003);
      summary["phi"] = quantity(0.6, 2e-4);
      if (sp == 2e-3 && j.seed == 2) summary["phi"]["trend"] = {{"t_statistic", -4.13}, {"drifting", true}};  // the older rule's flag
      if (sp == 1e-3 && j.seed == 2) summary["mu"]["trend"] = {{"t_statistic", 5.0}, {"p_value", 0.0012}, {"drifting", true}};
      summary["shear_rate"] = quantity(1e-3, 0.0);
      summary["inertial_number"] = quantity(1e-3 / std::sqrt(mean), 1e-5);
      ASSERT_TRUE(store.finish_done(*claimed, me, summary, Timeseries{}, "measured"));
    }
  }
  std::string out, err;
  ASSERT_EQ(cli(dir, {"analyse", db, "--what", "protocol", "--format", "json"}, &out, &err), 0) << err;
  const nlohmann::json j = nlohmann::json::parse(out);
  const auto& rows = j["protocol"]["rows"];
  ASSERT_EQ(rows.size(), 2u) << out;
  std::set<std::string> reasons;
  for (const auto& r : rows) {
    reasons.insert(r["reason"].get<std::string>());
    EXPECT_EQ(r["shear_rate"].get<double>(), 1e-3) << "the imposed rate names the point: " << r.dump();
  }
  EXPECT_EQ(*reasons.begin(), "sigma_yy = 0.00105 +- 1e-05 is +5 % off its set point 0.001 (more than 1 % and 5 standard "
                              "errors); still drifting: mu (p = 0.0012)");
  EXPECT_EQ(*reasons.rbegin(), "still drifting: phi (t = -4.13: |t| > 3, the rule of summaries before 2026-12-21)");
  EXPECT_NE(j["protocol"]["notes"].dump().find("4 of 6"), std::string::npos) << j["protocol"].dump();

  Store store(db, Store::Access::Read);
  grains::analysis::Selection sel;
  for (bool keep : {false, true}) {
    sel.keep_unheld = keep;
    const auto points = grains::analysis::load_state_points(store, sel);
    ASSERT_EQ(points.size(), 2u);
    for (const auto& p : points) EXPECT_EQ(p.realisations, keep ? 3 : 2) << p.set_sigma_yy;
  }
}

TEST(AnalysisCli, ReconstructionMatchesTheDirectRunsAndSlopesHaveTheModelsSigns) {
  ScratchDir dir("analysis");
  const std::string db = synthetic_store(dir);
  std::string out, err;
  ASSERT_EQ(cli(dir, {"analyse", db, "--what", "reconstruction", "--phi", "0.6,0.59", "--format", "json"}, &out, &err), 0)
      << err;
  const nlohmann::json j = nlohmann::json::parse(out);
  int on_curve = 0;
  for (const auto& r : j["reconstruction"]["rows"]) {
    const double phi = r["phi"].get<double>(), s = r["set_sigma_yy"].get<double>();
    const double exact = 1e-3 * std::exp((0.60 + 0.008 * std::log(s / 1e-3) - phi) / 0.012);
    EXPECT_NEAR(r["shear_rate"].get<double>() / exact, 1.0, 0.02) << r.dump();  // seeds wobble by 5e-4 in phi
    ++on_curve;
  }
  EXPECT_GE(on_curve, 5);
  int compared = 0, with_z = 0;
  double z2 = 0;
  for (const auto& r : j["direct_comparison"]["rows"]) {
    if (r["z_sigma_xy"].is_number()) z2 += std::pow(r["z_sigma_xy"].get<double>(), 2), ++with_z;
    if (r["phi"].get<double>() != 0.6) continue;
    ASSERT_TRUE(r["z_sigma_yy"].is_number()) << r.dump();
    EXPECT_LT(std::fabs(r["z_sigma_yy"].get<double>()), 3.0) << r.dump();
    EXPECT_LT(std::fabs(r["z_sigma_xy"].get<double>()), 3.0) << r.dump();
    ++compared;
  }
  EXPECT_EQ(compared, 2);
  // The sum of z^2 the notes give is that of the rows.
  ASSERT_GE(with_z, 2);
  const std::string notes = j["direct_comparison"]["notes"].dump();
  std::ostringstream sum;
  sum << "sum of z^2 over the rows (every branch counted): sigma_xy " << grains::campaign::short_number(z2) << " over "
      << with_z << ",";
  EXPECT_NE(notes.find(sum.str()), std::string::npos) << sum.str() << " in " << notes;
  // Slopes: mu rises with I, phi falls with I at fixed Sigma_yy and at fixed rate: no pink, no green.
  ASSERT_EQ(cli(dir, {"analyse", db, "--what", "slopes", "--format", "csv", "--section", "windows"}, &out, &err), 0) << err;
  EXPECT_EQ(out.rfind("derivative,at_fixed,value,sign,I_lo,I_hi,intervals,significant_intervals,holm_p,tested\n", 0), 0u) << out;
  EXPECT_EQ(out.find("dmu_dI"), std::string::npos) << out;
  EXPECT_NE(out.find("dphi_dI,shear_rate,"), std::string::npos);
  EXPECT_EQ(out.find("dphi_dI,shear_rate,0.001,1,"), std::string::npos) << "no dphi/dI|gdot > 0 window: " << out;
  ASSERT_EQ(cli(dir, {"analyse", db, "--what", "slopes", "--format", "json"}, &out), 0);
  const nlohmann::json s = nlohmann::json::parse(out);
  ASSERT_FALSE(s["slope_identity"]["rows"].empty());
  // The chance expectation names the number of intervals tested.
  const std::string chance = "by chance: of these " + std::to_string(s["slopes"]["rows"].size()) + " intervals";
  EXPECT_NE(s["slopes"]["notes"].dump().find(chance), std::string::npos) << s["slopes"]["notes"].dump();
  for (const auto& r : s["slope_identity"]["rows"]) EXPECT_EQ(r["same_sign"], 1) << r.dump();
  // Everything at once, as tables.
  ASSERT_EQ(cli(dir, {"analyse", db}, &out, &err), 0) << err;
  for (const char* section : {"== bistability", "== reconstruction", "== direct_comparison", "== slopes", "== windows",
                              "== slope_identity", "== banding"})
    EXPECT_NE(out.find(section), std::string::npos) << section;
  EXPECT_NE(out.find("has banding profiles"), std::string::npos) << "banding is reported as unavailable";
}

TEST(AnalysisCli, BadInputIsNamed) {
  ScratchDir dir("analysis");
  std::string out, err;
  EXPECT_EQ(cli(dir, {"analyse", dir.path("none.sqlite")}, &out, &err), 2);
  EXPECT_NE(err.find("no campaign store at"), std::string::npos) << err;
  write_json(dir.path("x.sqlite"), {{"not", "sqlite"}});
  EXPECT_EQ(cli(dir, {"plot", dir.path("x.sqlite"), "--figure", "mu_I", "--out", dir.path("a.png")}, &out, &err), 2);
  EXPECT_NE(err.find("is not an SQLite database"), std::string::npos) << err;
  {
    Store empty(dir.path("empty.sqlite"), Store::Access::Write);
  }
  EXPECT_EQ(cli(dir, {"analyse", dir.path("empty.sqlite"), "--what", "slopes"}, &out, &err), 2);
  EXPECT_NE(err.find("no finished jobs in"), std::string::npos) << err;
  const std::string db = synthetic_store(dir);
  EXPECT_EQ(cli(dir, {"plot", db, "--figure", "mu_K", "--out", dir.path("a.png")}, &out, &err), 2);
  EXPECT_NE(err.find("unknown figure 'mu_K'; allowed: mu_I, phi_I, mu_J, phi_J, fixed_rate, flow_curves, histograms, "
                     "timeseries, spacetime"),
            std::string::npos)
      << err;
  EXPECT_EQ(cli(dir, {"plot", db, "--figure", "mu_I", "--out", dir.path("a.pdf")}, &out, &err), 2);
  EXPECT_NE(err.find("unknown image format '.pdf'; allowed: .png, .svg"), std::string::npos) << err;
  EXPECT_EQ(cli(dir, {"plot", db, "--figure", "spacetime", "--out", dir.path("s.png")}, &out, &err), 2);
  EXPECT_NE(err.find("has banding profiles"), std::string::npos) << err;
  EXPECT_EQ(cli(dir, {"analyse", db, "--what", "reconstruction", "--format", "csv"}, &out, &err), 2);
  EXPECT_NE(err.find("--format csv writes one table"), std::string::npos) << err;
  EXPECT_EQ(cli(dir, {"analyse", db, "--campaign", "nope"}, &out, &err), 2);
  EXPECT_NE(err.find("campaign 'nope' is not in"), std::string::npos) << err;
  EXPECT_EQ(cli(dir, {"analyse", db, "--what", "bistability", "--quantity", "no_such_column"}, &out, &err), 2);
  EXPECT_NE(err.find("have no column 'no_such_column'"), std::string::npos) << err;
}

TEST(AnalysisCli, FiguresAreDrawn) {
  if (!have_gnuplot()) GTEST_SKIP() << "gnuplot is not installed (scripts/setup.sh installs gnuplot-nox)";
  ScratchDir dir("analysis");
  const std::string db = synthetic_store(dir);
  std::string out, err;
  for (const char* figure : {"mu_I", "phi_I", "fixed_rate", "flow_curves", "histograms", "timeseries"}) {
    const std::string png = dir.path(std::string(figure) + ".png");
    const std::string campaign = figure == std::string("histograms") || figure == std::string("timeseries") ? "fv" : "fns";
    ASSERT_EQ(cli(dir, {"plot", db, "--figure", figure, "--out", png, "--campaign", campaign}, &out, &err), 0)
        << figure << ": " << err;
    EXPECT_TRUE(is_png(png)) << figure;
  }
  // flow_curves with the direct runs (all campaigns) and SVG output; data kept on request.
  const std::string svg = dir.path("flow.svg");
  ASSERT_EQ(cli(dir, {"plot", db, "--figure", "flow_curves", "--out", svg, "--data-dir", dir.path("flow_data")}, &out, &err), 0)
      << err;
  EXPECT_NE(read_text(svg).find("<svg"), std::string::npos);
  EXPECT_TRUE(std::filesystem::exists(dir.path("flow_data/figure.gp")));
  EXPECT_TRUE(std::filesystem::exists(dir.path("flow_data/direct_0.dat")));
  // Histograms of chosen state points only.
  ASSERT_EQ(cli(dir, {"plot", db, "--figure", "histograms", "--shear-rate", "1e-4", "--out", dir.path("h.png"),
                      "--data-dir", dir.path("h_data")}, &out, &err), 0) << err;
  EXPECT_TRUE(std::filesystem::exists(dir.path("h_data/hist_1.dat")));
  EXPECT_FALSE(std::filesystem::exists(dir.path("h_data/hist_2.dat")));
  EXPECT_EQ(cli(dir, {"plot", db, "--figure", "histograms", "--phi", "0.3", "--out", dir.path("h.png")}, &out, &err), 2);
  EXPECT_NE(err.find("no state point matches"), std::string::npos) << err;
  // On a log axis (states decades apart): bins of log10, the fits as densities of log10.
  ASSERT_EQ(cli(dir, {"plot", db, "--figure", "histograms", "--shear-rate", "1e-4", "--log-x", "--out", dir.path("hl.png"),
                      "--data-dir", dir.path("hl_data")}, &out, &err), 0) << err;
  EXPECT_TRUE(is_png(dir.path("hl.png")));
  const std::string lgp = read_text(dir.path("hl_data/figure.gp"));
  EXPECT_NE(lgp.find("*(10**x)*log(10)"), std::string::npos) << lgp;
  EXPECT_NE(lgp.find("set format x '10^{%.0f}'"), std::string::npos) << lgp;
  EXPECT_EQ(cli(dir, {"plot", db, "--figure", "mu_I", "--log-x", "--out", dir.path("hl.png")}, &out, &err), 2);
  EXPECT_NE(err.find("--log-x is for --figure histograms"), std::string::npos) << err;
  // Fig. 1b,d: a zoomed range of I; the grey references (Jop on mu, Boyer on phi); windows
  // labelled with their significance.
  ASSERT_EQ(cli(dir, {"plot", db, "--figure", "phi_I", "--campaign", "fns", "--x-range", "1e-4:1e-2", "--out",
                      dir.path("z.png"), "--data-dir", dir.path("z_data")}, &out, &err), 0) << err;
  const std::string zgp = read_text(dir.path("z_data/figure.gp"));
  EXPECT_NE(zgp.find("set xrange [0.0001:0.01]"), std::string::npos) << zgp;
  EXPECT_NE(zgp.find("boyer(x)"), std::string::npos) << zgp;
  EXPECT_EQ(cli(dir, {"plot", db, "--figure", "mu_I", "--x-range", "1e-2:1e-4", "--out", dir.path("z.png")}, &out, &err), 2);
  EXPECT_NE(err.find("--x-range"), std::string::npos) << err;
  // Fig. 1e: the held Sigma_yy of a fixed-Sigma_yy point against its set point (dashed).
  ASSERT_EQ(cli(dir, {"plot", db, "--figure", "timeseries", "--protocols", "fixed_normal_stress", "--quantity", "sigma_yy",
                      "--campaign", "fns", "--shear-rate", "1e-4", "--out", dir.path("e.png"), "--data-dir", dir.path("e_data")},
                &out, &err), 0) << err;
  EXPECT_TRUE(is_png(dir.path("e.png")));
  const std::string gp = read_text(dir.path("e_data/figure.gp"));
  EXPECT_NE(gp.find("first 0.001 to graph 1, first 0.001 nohead dt 2"), std::string::npos) << gp;  // Sigma_yy = 1e-3
  EXPECT_NE(gp.find("fixed Σ_{yy} = 0.004"), std::string::npos) << gp;
  EXPECT_NE(gp.find(", n = 2)'"), std::string::npos) << "two seeds in the synthetic store: " << gp;
  EXPECT_EQ(gp.find("logscale"), std::string::npos) << gp;
}

TEST(AnalysisCli, WetCampaignIsAnalysedAndDrawnAgainstJ) {
  ScratchDir dir("analysis");
  const std::string db = synthetic_wet_store(dir);
  std::string out, err;
  ASSERT_EQ(cli(dir, {"analyse", db, "--what", "slopes", "--format", "json"}, &out, &err), 0) << err;
  const nlohmann::json a = nlohmann::json::parse(out);
  // The windows are in J: dmu_dJ < 0 below the minimum at J = 0.01 on both curves (J from
  // 5e-5 and 1e-4 up), ending within one grid step (a factor 3) of it.
  int pink = 0;
  const std::string text = a.dump();
  EXPECT_EQ(text.find("dmu_dI"), std::string::npos) << "a wet campaign's slopes are against J";
  ASSERT_TRUE(a.contains("windows")) << text;
  for (const auto& row : a["windows"]["rows"]) {
    ASSERT_TRUE(row.contains("J_lo")) << row.dump();
    if (row["derivative"] != "dmu_dJ" || row["at_fixed"] != "sigma_yy") continue;
    ++pink;
    EXPECT_LE(row["J_lo"].get<double>(), 1.0001e-3);
    EXPECT_GT(row["J_hi"].get<double>(), 0.01 / 3.1);
    EXPECT_LT(row["J_hi"].get<double>(), 0.01 * 3.1);
  }
  EXPECT_EQ(pink, 2) << text;
  // J and St are query columns too (aliases of viscous_number and stokes_number).
  ASSERT_EQ(cli(dir, {"query", db, "--where", "sigma_yy=1e-2 and shear_rate=1e-3", "--columns", "J,St,mu", "--format", "csv"},
                &out, &err), 0)
      << err;
  EXPECT_NE(out.find("J,J_stderr,St,St_stderr,mu"), std::string::npos) << out;
  EXPECT_NE(out.find("\n0.01,"), std::string::npos) << out;
  EXPECT_NE(out.find(",0.01,"), std::string::npos) << "St = 1e-3 / 0.1: " << out;
  if (have_gnuplot()) {
    for (const char* figure : {"mu_J", "phi_J", "fixed_rate"}) {
      const std::string png = dir.path(std::string(figure) + ".png");
      ASSERT_EQ(cli(dir, {"plot", db, "--figure", figure, "--out", png, "--data-dir", dir.path(figure)}, &out, &err), 0)
          << figure << ": " << err;
      EXPECT_TRUE(is_png(png)) << figure;
    }
    // The data columns are J: the first point of the Sigma_yy = 1e-2 curve has J = 0.1 * 1e-4 / 1e-2.
    const std::string table = read_text(dir.path("mu_J/curve_0.dat"));
    EXPECT_NE(table.find("# J J_err mu"), std::string::npos) << table;
    EXPECT_NE(table.find("\n0.001 "), std::string::npos) << table;
    // The windows are named below the axis with their curve and significance, over a bar that
    // spans them; the two curves' windows overlap in J, so their labels take two rows, and the
    // margin makes room for both.
    const std::string gp = read_text(dir.path("mu_J/figure.gp"));
    EXPECT_NE(gp.find("'Σ_{yy} = 0.01: "), std::string::npos) << gp;
    EXPECT_NE(gp.find("'Σ_{yy} = 0.02: "), std::string::npos) << gp;
    EXPECT_NE(gp.find(" sig., Holm p < 0.0001' at graph "), std::string::npos) << gp;
    EXPECT_NE(gp.find("offset 0, -3.5 font"), std::string::npos) << "second row: " << gp;
    EXPECT_NE(gp.find("set bmargin 5.9\n"), std::string::npos) << gp;
    EXPECT_NE(gp.find("set xlabel 'J' offset 0, -2.4"), std::string::npos) << gp;
    EXPECT_NE(gp.find("set arrow 2 from graph "), std::string::npos) << gp;
    EXPECT_NE(gp.find("title 'Σ_{yy} = 0.01 (n = 1)'"), std::string::npos) << "the realisations in the key: " << gp;
  }
  // mu_J of a dry store is refused, with the figure to use instead.
  const std::string dry = synthetic_store(dir);
  EXPECT_EQ(cli(dir, {"plot", dry, "--figure", "mu_J", "--campaign", "fns", "--out", dir.path("x.png")}, &out, &err), 2);
  EXPECT_NE(err.find("needs wet (lubricated)"), std::string::npos) << err;
}

TEST(AnalysisCli, ProfilesOfARealCampaignAreStoredAnalysedAndDrawn) {
  ScratchDir dir("analysis");
  nlohmann::json scene = tiny_scene(0.3);
  scene["run"]["sample_every_strain"] = 0.01;
  scene["observables"] = {{"profiles", {{"bins", 4}, {"axis", "both"}, {"every_strain", 0.01}}}};
  const nlohmann::json c = {{"name", "prof"},
                            {"base_scene", scene},
                            {"axes", {{{"path", "protocol.shear_rate"}, {"values", {0.01}}}}},
                            {"seeds", 1},
                            {"store", {{"path", dir.path("prof.sqlite")}, {"timeseries", "all"}}},
                            {"resources", {{"concurrent_jobs", 1}}}};
  write_json(dir.path("prof.json"), c);
  std::string out, err;
  ASSERT_EQ(cli(dir, {"campaign", "run", dir.path("prof.json"), "--quiet"}, &out, &err), 0) << err;
  const std::string db = dir.path("prof.sqlite");
  {
    Database d(db, Database::Mode::ReadOnly);
    // 0.32 strain of samples (transient 0.02 + 0.3), 4 slabs, both axes, all rows kept.
    EXPECT_EQ(d.scalar_integer("SELECT count(*) FROM profiles WHERE axis = 'y'"), 32 * 4);
    EXPECT_EQ(d.scalar_integer("SELECT count(*) FROM profiles WHERE axis = 'z'"), 32 * 4);
    EXPECT_EQ(d.scalar_integer("SELECT count(*) FROM profiles WHERE axis = 'z' AND sigma_xy IS NULL"), 0);
    EXPECT_EQ(d.scalar_integer("SELECT count(DISTINCT bin) FROM profiles"), 4);
  }
  ASSERT_EQ(cli(dir, {"analyse", db, "--what", "banding", "--format", "json"}, &out, &err), 0) << err;
  const nlohmann::json j = nlohmann::json::parse(out);
  ASSERT_EQ(j["banding"]["rows"].size(), 2u);
  EXPECT_EQ(j["banding"]["rows"][0]["axis"], "y");
  EXPECT_EQ(j["banding"]["rows"][0]["quantity"], "inertial_number");
  EXPECT_EQ(j["banding"]["rows"][1]["quantity"], "sigma_xy");
  EXPECT_EQ(j["banding"]["rows"][1]["samples"], 30);
  if (!have_gnuplot()) GTEST_SKIP() << "gnuplot is not installed";
  for (const char* axis : {"y", "z"}) {
    const std::string png = dir.path(std::string("st_") + axis + ".png");
    ASSERT_EQ(cli(dir, {"plot", db, "--figure", "spacetime", "--axis", axis, "--out", png}, &out, &err), 0) << err;
    EXPECT_TRUE(is_png(png));
  }
}
