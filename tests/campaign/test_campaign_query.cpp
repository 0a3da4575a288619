// grains query over a real campaign store: filters on parameters and results, columns,
// per-job and ensemble rows (compared with the SQL view and with numbers computed here),
// the output formats, errors that name the column, and the SQL examples of docs/campaign.md
// run as written.
#include <cmath>
#include <regex>
#include <sstream>

#include <gtest/gtest.h>

#include "analysis/dataset.hpp"
#include "campaign/query.hpp"
#include "campaign/scheduler.hpp"
#include "campaign/text_table.hpp"
#include "campaign_support.hpp"
#include "core/error.hpp"

namespace grains::campaign {
namespace {

using testing::ScratchDir;

class CampaignQuery : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    dir_ = new ScratchDir("query");
    db_ = dir_->path("q.sqlite");
    const CampaignSpec spec = parse_campaign(testing::tiny_campaign("q", 3));
    Store store(db_, Store::Access::Write);
    store.register_campaign(spec, expand(spec));
    SchedulerOptions o = scheduler_options(spec, {}, 2);
    o.executable = GRAINS_EXE;
    o.progress = false;
    Scheduler scheduler(store, spec, o);
    const RunReport r = scheduler.run();
    ASSERT_EQ(r.exit_code(), 0);
    ASSERT_EQ(r.counts.get(job_state::done), 12);
  }
  static void TearDownTestSuite() {
    delete dir_;
    dir_ = nullptr;
  }
  QueryResult query(QueryOptions o) {
    Store store(db_, Store::Access::Read);
    return run_query(store, o);
  }
  static std::size_t column(const QueryResult& r, const std::string& label) {
    for (std::size_t k = 0; k < r.columns.size(); ++k)
      if (r.columns[k].label == label) return k;
    ADD_FAILURE() << "no column " << label;
    return 0;
  }
  static ScratchDir* dir_;
  static std::string db_;
};
ScratchDir* CampaignQuery::dir_ = nullptr;
std::string CampaignQuery::db_;

TEST(TextTable, AMeanIsShownToTwoDigitsOfItsErrorAndARoundingResidueIsNoError) {
  EXPECT_EQ(with_error(0.42113, 0.0032), "0.4211 ± 0.0032");
  EXPECT_EQ(with_error(1.2345e-5, 3.1e-7), "1.234e-05 ± 3.1e-07");
  EXPECT_EQ(with_error(0.001, std::nullopt), "0.001");
  EXPECT_EQ(with_error(0.001, 0.0), "0.001");
  // The scatter of a constant series (a set shear rate, St at one rate): 1e-16 of it.
  EXPECT_EQ(with_error(1e-3, 6.7e-20), "0.001");
  EXPECT_EQ(with_error(0.1, 4.0e-18), "0.1");
  EXPECT_EQ(with_error(1e-3, 1e-9), "1.0000000e-03 ± 1.0e-09") << "a small but real error keeps its digits";
}

TEST_F(CampaignQuery, DefaultColumnsListEveryJobWithItsParametersAndResults) {
  const QueryResult r = query({});
  ASSERT_EQ(r.rows.size(), 12u);
  for (const char* c : {"job_id", "phi", "shear_rate", "seed", "state", "mu", "I", "sigma_yy"}) (void)column(r, c);
  const std::size_t mu = column(r, "mu"), state = column(r, "state");
  EXPECT_TRUE(r.columns[mu].has_error);
  for (const auto& row : r.rows) {
    EXPECT_EQ(row[state].text, "done");
    EXPECT_TRUE(row[mu].is_number());
    EXPECT_TRUE(row[mu].error.has_value());
  }
  // Sorted by the axes, then the seed.
  EXPECT_EQ(r.rows[0][column(r, "phi")].number(), 0.56);
  EXPECT_EQ(r.rows[0][column(r, "shear_rate")].number(), 0.005);
  EXPECT_EQ(r.rows[0][column(r, "seed")].integer, 1);
  EXPECT_EQ(r.rows[2][column(r, "seed")].integer, 3);
}

TEST_F(CampaignQuery, FiltersOnParametersAndResultsCombine) {
  QueryOptions o;
  o.where = {"phi=0.58"};
  EXPECT_EQ(query(o).rows.size(), 6u);
  o.where = {"phi=0.58", "shear_rate<0.008"};
  EXPECT_EQ(query(o).rows.size(), 3u);
  o.where = {"phi = 0.58 and shear_rate < 0.008 and seed != 2"};
  EXPECT_EQ(query(o).rows.size(), 2u);
  o.where = {"protocol.phi=0.5800000000001"};  // numbers compare with a relative tolerance
  EXPECT_EQ(query(o).rows.size(), 6u);
  o.where = {"state=done", "protocol.type=fixed_volume"};
  EXPECT_EQ(query(o).rows.size(), 12u);
  // On results: mu above its median keeps half the jobs.
  o = {};
  o.columns = {"job_id,mu"};
  std::vector<double> mu;
  for (const auto& row : query(o).rows) mu.push_back(row[1].number());
  std::sort(mu.begin(), mu.end());
  std::ostringstream median;
  median.precision(17);
  median << 0.5 * (mu[5] + mu[6]);
  o.where = {"mu>" + median.str()};
  const QueryResult high = query(o);
  EXPECT_EQ(high.rows.size(), 6u);
  for (const auto& row : high.rows) EXPECT_GT(row[1].number(), mu[5]);
  // A job id prefix.
  const std::string id = high.rows[0][0].text;
  o.where = {"job_id=" + id.substr(0, 8)};
  ASSERT_EQ(query(o).rows.size(), 1u);
  EXPECT_EQ(query(o).rows[0][0].text, id);
}

TEST_F(CampaignQuery, EnsembleRowsAverageTheSeedsAndMatchTheSqlView) {
  QueryOptions per_job;
  per_job.columns = {"phi,shear_rate,mu,I,sigma_yy"};
  const QueryResult jobs = query(per_job);
  QueryOptions o;
  o.ensemble = true;
  o.error_rule = EnsembleError::Across;  // the scatter alone: what is computed below and the view's stderr
  o.columns = {"phi,shear_rate,n,mu,I,sigma_yy,mu.stderr"};
  const QueryResult ens = query(o);
  ASSERT_EQ(ens.rows.size(), 4u);
  Database db(db_, Database::Mode::ReadOnly);
  for (std::size_t p = 0; p < 4; ++p) {
    const auto& row = ens.rows[p];
    EXPECT_EQ(row[2].integer, 3);
    for (std::size_t q : {3u, 4u, 5u}) {
      // From the per-job rows of this state point.
      std::vector<double> x;
      for (const auto& j : jobs.rows)
        if (j[0].number() == row[0].number() && j[1].number() == row[1].number()) x.push_back(j[q - 1].number());
      ASSERT_EQ(x.size(), 3u);
      const double mean = (x[0] + x[1] + x[2]) / 3;
      double ss = 0;
      for (double v : x) ss += (v - mean) * (v - mean);
      const double sem = std::sqrt(ss / 2 / 3);
      EXPECT_NEAR(row[q].number(), mean, 1e-12 * std::fabs(mean));
      ASSERT_TRUE(row[q].error);
      EXPECT_NEAR(*row[q].error, sem, 1e-9 * sem);
      // The ensemble view gives the same numbers.
      const std::string quantity = ens.columns[q].label == "I" ? "inertial_number" : ens.columns[q].label;
      Statement st = db.prepare(
          "SELECT e.n, e.mean, e.stderr FROM ensemble e WHERE e.quantity = ? "
          "AND abs(json_extract(e.parameters, '$.\"protocol.phi\"') - ?) < 1e-12 "
          "AND abs(json_extract(e.parameters, '$.\"protocol.shear_rate\"') - ?) < 1e-12");
      st.bind(1, quantity).bind(2, row[0].number()).bind(3, row[1].number());
      ASSERT_TRUE(st.step()) << quantity;
      EXPECT_EQ(st.integer(0), 3);
      EXPECT_NEAR(st.real(1), mean, 1e-12 * std::fabs(mean));
      EXPECT_NEAR(st.real(2), sem, 1e-9 * sem);
    }
    EXPECT_EQ(row[6].number(), *row[3].error) << "mu.stderr is the error of mu";
  }
  // Filters on results apply to the averages, the others to the jobs averaged.
  o.where = {"seed<=2"};
  for (const auto& row : query(o).rows) EXPECT_EQ(row[2].integer, 2);
  o.where = {"mu>" + std::to_string(ens.rows[1][3].number() - 1e-9), "phi=0.56"};
  for (const auto& row : query(o).rows) EXPECT_GT(row[3].number(), ens.rows[1][3].number() - 1e-9);
}

TEST_F(CampaignQuery, EnsembleRowsAreTheNumbersTheAnalysesUse) {
  // One function (campaign/ensemble.hpp) for both: query --ensemble and the state points every
  // analysis and figure reads give the same mean and error, under either rule.
  Store store(db_, Store::Access::Read);
  for (const EnsembleError rule : {EnsembleError::Larger, EnsembleError::Across}) {
    QueryOptions o;
    o.ensemble = true;
    o.error_rule = rule;
    o.columns = {"phi,shear_rate,n,mu,I,sigma_yy,z"};
    const QueryResult ens = query(o);
    grains::analysis::Selection sel;
    sel.error_rule = rule;
    const auto points = grains::analysis::load_state_points(store, sel);
    ASSERT_EQ(points.size(), ens.rows.size());
    for (const auto& row : ens.rows) {
      const auto p = std::find_if(points.begin(), points.end(), [&](const auto& sp) {
        return sp.set_phi == row[0].number() && sp.set_shear_rate == row[1].number();
      });
      ASSERT_NE(p, points.end());
      EXPECT_EQ(row[2].integer, p->realisations);
      const grains::analysis::Value* values[] = {&p->mu, &p->inertial_number, &p->sigma_yy, &p->z};
      for (int q = 0; q < 4; ++q) {
        EXPECT_EQ(row[3 + q].number(), values[q]->mean) << ens.columns[3 + q].label;
        ASSERT_TRUE(row[3 + q].error);
        EXPECT_EQ(*row[3 + q].error, values[q]->stderr_) << ens.columns[3 + q].label << " " << ensemble_error_name(rule);
      }
    }
  }
  // And the view's stderr_larger is the default rule.
  Database db(db_, Database::Mode::ReadOnly);
  QueryOptions o;
  o.ensemble = true;
  o.columns = {"phi,shear_rate,mu"};
  for (const auto& row : query(o).rows) {
    Statement st = db.prepare(
        "SELECT stderr_larger FROM ensemble WHERE quantity = 'mu' "
        "AND abs(json_extract(parameters, '$.\"protocol.phi\"') - ?) < 1e-12 "
        "AND abs(json_extract(parameters, '$.\"protocol.shear_rate\"') - ?) < 1e-12");
    st.bind(1, row[0].number()).bind(2, row[1].number());
    ASSERT_TRUE(st.step());
    EXPECT_NEAR(st.real(0), *row[2].error, 1e-12 * *row[2].error);
  }
}

TEST_F(CampaignQuery, OutputsAlignedTablesCsvAndJson) {
  QueryOptions o;
  o.ensemble = true;
  o.columns = {"phi,shear_rate,n,mu"};
  const QueryResult r = query(o);
  const std::string table = format_query(r, "table");
  std::istringstream lines(table);
  std::string header, rule, first;
  std::getline(lines, header);
  std::getline(lines, rule);
  std::getline(lines, first);
  EXPECT_NE(header.find("shear_rate"), std::string::npos);
  EXPECT_EQ(rule.find_first_not_of("- "), std::string::npos);
  EXPECT_NE(first.find("±"), std::string::npos) << table;
  EXPECT_EQ(std::count(table.begin(), table.end(), '\n'), 6) << table;

  const std::string csv = format_query(r, "csv");
  std::istringstream cl(csv);
  std::getline(cl, header);
  EXPECT_EQ(header, "phi,shear_rate,n,mu,mu_stderr");
  std::getline(cl, first);
  double phi = 0, rate = 0, mean = 0, err = 0;
  int n = 0;
  ASSERT_EQ(std::sscanf(first.c_str(), "%lf,%lf,%d,%lf,%lf", &phi, &rate, &n, &mean, &err), 5) << first;
  EXPECT_EQ(mean, r.rows[0][3].number()) << "CSV keeps every digit";
  EXPECT_EQ(err, *r.rows[0][3].error);

  const nlohmann::json j = nlohmann::json::parse(format_query(r, "json"));
  ASSERT_EQ(j.size(), 4u);
  EXPECT_EQ(j[0]["n"], 3);
  EXPECT_EQ(j[0]["mu"].get<double>(), r.rows[0][3].number());
  EXPECT_EQ(j[0]["mu_stderr"].get<double>(), *r.rows[0][3].error);
}

TEST_F(CampaignQuery, BadColumnsAndFiltersNameWhatIsAllowed) {
  auto error = [&](QueryOptions o) -> std::string {
    try {
      (void)query(o);
    } catch (const InputError& e) {
      return e.what();
    }
    return "";
  };
  QueryOptions o;
  o.columns = {"phi,muu"};
  EXPECT_NE(error(o).find("'muu': unknown name; allowed: parameters (phi, shear_rate"), std::string::npos) << error(o);
  o.columns = {"n"};
  EXPECT_NE(error(o).find("only with --ensemble"), std::string::npos);
  o.columns = {"seed"};
  o.ensemble = true;
  EXPECT_NE(error(o).find("not available with --ensemble"), std::string::npos);
  o = {};
  o.where = {"sigma_yy 1e-3"};
  EXPECT_NE(error(o).find("no comparison; allowed: NAME OP VALUE"), std::string::npos) << error(o);
  o.where = {"protocol.phy=0.5"};
  EXPECT_NE(error(o).find("no job's scene has this field"), std::string::npos) << error(o);
  o.where = {"mu>"};
  EXPECT_NE(error(o).find("no value"), std::string::npos) << error(o);
  // A numeric name against text is an error naming it (it used to print "(no rows)").
  o.where = {"mu=1; DROP TABLE jobs"};
  EXPECT_NE(error(o).find("mu is a number, got '1; DROP TABLE jobs'; allowed: a number"), std::string::npos) << error(o);
  o.where = {"seed=first"};
  EXPECT_NE(error(o).find("seed is a number"), std::string::npos) << error(o);
  o.where = {"phi.stderr<small"};
  EXPECT_NE(error(o).find("is a number"), std::string::npos) << error(o);
  o.where = {"state=done", "outcome=completed", "protocol.type=fixed_volume"};  // text names take text
  EXPECT_EQ(error(o), "");
}

TEST_F(CampaignQuery, TheSqlExamplesOfTheGuideRunAsWritten) {
  const std::string guide = testing::read_text(std::string(GRAINS_SOURCE_DIR) + "/docs/campaign.md");
  ASSERT_FALSE(guide.empty());
  const std::regex block("```sql\\n([\\s\\S]*?)```");
  Database db(db_, Database::Mode::ReadOnly);
  int examples = 0;
  for (auto it = std::sregex_iterator(guide.begin(), guide.end(), block); it != std::sregex_iterator(); ++it) {
    std::string sql = (*it)[1].str();
    // Each statement of the block returns rows on this store.
    std::size_t start = 0;
    while (true) {
      const std::size_t end = sql.find(';', start);
      if (end == std::string::npos) break;
      const std::string statement = sql.substr(start, end - start);
      start = end + 1;
      if (statement.find_first_not_of(" \n") == std::string::npos) continue;
      Statement st = db.prepare(statement);
      EXPECT_TRUE(st.step()) << "no rows from the guide's example:\n" << statement;
      ++examples;
    }
  }
  EXPECT_GE(examples, 4);
}

}  // namespace
}  // namespace grains::campaign
