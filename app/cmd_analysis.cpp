// grains analyse / grains plot: the paper's analyses and figures from a campaign store (analysis/).
#include <iostream>
#include <memory>

#include "analysis/plot.hpp"
#include "analysis/report.hpp"
#include "app/commands.hpp"
#include "core/error.hpp"

namespace grains::cli {

namespace {

using namespace grains::analysis;

struct AnalyseArgs {
  std::string db, campaign, what = "all", format = "table", criterion = "bic", quantity = "sigma_xy", job, section;
  double fit_max_rate = 4e-4;
  std::vector<double> phi;
  std::vector<std::string> protocols = {"fixed_volume"};
  int bootstrap = 200;
  bool keep_unheld = false;
  bool drop_start_up = false;
  std::string error_rule = "larger";
};

struct PlotArgs {
  std::string db, campaign, figure, out, job, axis, data_dir, title, criterion = "bic";
  std::vector<std::string> state_points;
  std::vector<double> phi;
  double shear_rate = 0;
  std::vector<std::string> protocols = {"fixed_volume"};
  std::string quantity = "sigma_xy";
  std::string x_range;
  bool log_x = false;
  bool keep_unheld = false;
};

BistabilityOptions bistability_options(const std::string& criterion, const std::vector<std::string>& protocols,
                                       const std::string& quantity, int bootstrap) {
  BistabilityOptions b;
  try {
    b.peaks.criterion = parse_criterion(criterion);
  } catch (const std::invalid_argument& e) {
    throw InputError(std::string("--criterion: ") + e.what());
  }
  b.protocols = protocols;
  if (b.protocols.size() == 1 && b.protocols[0] == "all") b.protocols.clear();
  b.quantity = quantity;
  b.peaks.bootstrap = bootstrap;
  return b;
}

int analyse(const AnalyseArgs& a) {
  campaign::Store store = open_store(a.db);
  AnalysisOptions o;
  if (a.what != "all") o.what = {a.what};
  if (!a.campaign.empty()) o.selection.campaign = a.campaign;
  o.selection.keep_unheld = a.keep_unheld;
  o.selection.error_rule = campaign::parse_ensemble_error(a.error_rule);
  o.phi_targets = a.phi;
  o.bistability = bistability_options(a.criterion, a.protocols, a.quantity, a.bootstrap);
  o.bistability.drop_start_up = a.drop_start_up;
  o.job = a.job;
  o.fit_max_rate = a.fit_max_rate;
  std::vector<Section> sections = run_analyses(store, o);
  if (!a.section.empty()) {
    std::erase_if(sections, [&](const Section& s) { return s.name != a.section; });
    if (sections.empty())
      throw InputError("--section " + a.section + ": not a section of this analysis (see --format json for the names)");
  }
  std::cout << format_sections(sections, a.format);
  return 0;
}

int plot(const PlotArgs& a) {
  campaign::Store store = open_store(a.db);
  PlotOptions o;
  o.figure = a.figure;
  o.out = a.out;
  if (!a.campaign.empty()) o.selection.campaign = a.campaign;
  o.selection.keep_unheld = a.keep_unheld;
  o.phi_targets = a.phi;
  o.job = a.job;
  o.axis = a.axis;
  o.state_points = a.state_points;
  o.shear_rate = a.shear_rate;
  o.data_dir = a.data_dir;
  o.title = a.title;
  o.log_x = a.log_x;
  if (a.log_x && a.figure != "histograms")
    throw InputError("--log-x is for --figure histograms (allowed there only), not " + a.figure);
  o.bistability = bistability_options(a.criterion, a.protocols, a.quantity, 200);
  if (!a.x_range.empty()) {
    const auto colon = a.x_range.find(':');
    try {
      if (colon == std::string::npos) throw std::invalid_argument("no colon");
      o.x_min = colon > 0 ? std::stod(a.x_range.substr(0, colon)) : 0;
      o.x_max = colon + 1 < a.x_range.size() ? std::stod(a.x_range.substr(colon + 1)) : 0;
    } catch (const std::exception&) {
      throw InputError("--x-range " + a.x_range + ": allowed: LO:HI, positive numbers (either may be empty), e.g. 1e-4:1e-2");
    }
    if (o.x_min < 0 || o.x_max < 0 || (o.x_min > 0 && o.x_max > 0 && o.x_min >= o.x_max))
      throw InputError("--x-range " + a.x_range + ": allowed: 0 < LO < HI (I or J), e.g. 1e-4:1e-2");
  }
  make_plot(store, o);
  std::cout << "wrote " << a.out << "\n";
  return 0;
}

}  // namespace

void add_analysis_commands(CLI::App& app, Action& action) {
  auto a = std::make_shared<AnalyseArgs>();
  CLI::App* an = app.add_subcommand(
      "analyse",
      "the paper's analyses of a campaign store (docs/analysis.md): bistability (P(Sigma_xy) fits), reconstruction "
      "(fixed-volume curves from fixed-Sigma_yy data), slopes (sign windows and the dSigma_yy/dgdot|phi check), banding");
  an->alias("analyze");
  an->add_option("db", a->db, "SQLite store of a campaign (results/<name>.sqlite)")->required();
  an->add_option("--what,-w", a->what, "all (default), protocol, bistability, reconstruction, slopes, flow or banding")
      ->check(CLI::IsMember({"all", "protocol", "bistability", "reconstruction", "slopes", "flow", "banding"}));
  an->add_option("--error-rule", a->error_rule,
                 "ensemble errors: larger (default: max of the scatter across realisations and the runs' own errors) "
                 "or across (the scatter only), as grains query --ensemble --error-rule")
      ->check(CLI::IsMember({"larger", "across"}));
  an->add_flag("--keep-unheld", a->keep_unheld,
               "keep fixed-stress jobs that missed their set point (> 1 % and > 2 standard errors) or still drift "
               "(default: left out, and listed by --what protocol)");
  an->add_option("--fit-max-rate", a->fit_max_rate,
                 "flow: the power-law fit of the fixed-volume flow curves uses the rates <= this (default 4e-4)")
      ->check(CLI::PositiveNumber);
  an->add_option("--format,-f", a->format, "table, csv (one section) or json")->check(CLI::IsMember({"table", "csv", "json"}));
  an->add_option("--section", a->section,
                 "only this table: protocol, bistability, state_visits, reconstruction, direct_comparison, slopes, windows, "
                 "slope_identity, flow_exponents, banding");
  an->add_option("--campaign", a->campaign, "only this campaign's jobs (a store may hold several)");
  an->add_option("--phi", a->phi, "reconstruction: target volume fractions (default: six across the covered range)")
      ->allow_extra_args(false)  // one value list per option, so DB may follow
      ->delimiter(',');
  an->add_option("--criterion", a->criterion, "bistability and banding: bic (default) or aic")
      ->check(CLI::IsMember({"bic", "aic"}));
  an->add_option("--quantity", a->quantity, "bistability: the time-series column to histogram (default sigma_xy)");
  an->add_option("--protocols", a->protocols,
                 "bistability: protocols whose state points are analysed (default fixed_volume; 'all')")
      ->allow_extra_args(false)  // one value list per option, so DB may follow
      ->delimiter(',');
  an->add_option("--bootstrap", a->bootstrap, "bistability: block-bootstrap resamples for two-peak errors (default 200)")
      ->check(CLI::Range(0, 100000));
  an->add_flag("--drop-start-up", a->drop_start_up,
               "bistability: refit each state point without the samples before the switch of a realisation that "
               "switched once, early, and never returned (one_way_early in state_visits: the start-up transient)");
  an->add_option("--job", a->job, "banding: only this job (id prefix)");
  an->callback([&action, a] { action = [a] { return analyse(*a); }; });

  auto p = std::make_shared<PlotArgs>();
  CLI::App* pl = app.add_subcommand(
      "plot", "figures from a campaign store, drawn by gnuplot, e.g.\n"
              "  grains plot results/fig1_small.sqlite --figure mu_I --out results/figs/mu_I.png");
  pl->add_option("db", p->db, "SQLite store of a campaign")->required();
  pl->add_option("--figure", p->figure, "mu_I, phi_I (dry), mu_J, phi_J (wet), fixed_rate, flow_curves, histograms, timeseries or spacetime")->required();
  pl->add_option("--out,-o", p->out, "output image: .png or .svg")->required();
  pl->add_option("--campaign", p->campaign, "only this campaign's jobs");
  pl->add_flag("--keep-unheld", p->keep_unheld, "keep fixed-stress jobs that did not hold their protocol (grains analyse --what protocol)");
  pl->add_option("--phi", p->phi,
                 "flow_curves: volume fractions of the reconstructed contours; histograms, timeseries: only state points at these")
      ->allow_extra_args(false)
      ->delimiter(',');
  pl->add_option("--job", p->job, "spacetime: job id prefix (default: the first job with profiles)");
  pl->add_option("--axis", p->axis, "spacetime: y or z (default: the job's first)")->check(CLI::IsMember({"y", "z"}));
  pl->add_option("--state-point", p->state_points, "histograms, timeseries: only these state points (id prefixes)")
      ->allow_extra_args(false)
      ->delimiter(',');
  pl->add_option("--shear-rate", p->shear_rate, "histograms, timeseries: only state points at this shear rate");
  pl->add_option("--x-range", p->x_range,
                 "mu_I, phi_I, mu_J, phi_J, fixed_rate: LO:HI, the range of I (J) drawn (the zoomed Fig. 1b,d)");
  pl->add_flag("--log-x", p->log_x,
               "histograms: bins and axis in log10 of the quantity, the fits drawn as densities of log10 (for states "
               "decades apart, e.g. unjammed and jammed at fixed volume)");
  pl->add_option("--quantity", p->quantity,
                 "histograms, timeseries: the time-series column drawn (default sigma_xy; sigma_yy with --protocols "
                 "fixed_normal_stress: the held stress against its set point, Fig. 1e)");
  pl->add_option("--protocols", p->protocols, "histograms, timeseries: protocols whose state points are drawn (default fixed_volume; 'all')")
      ->allow_extra_args(false)  // one value list per option, so DB may follow
      ->delimiter(',');
  pl->add_option("--criterion", p->criterion, "histograms, spacetime: bic (default) or aic")->check(CLI::IsMember({"bic", "aic"}));
  pl->add_option("--data-dir", p->data_dir, "keep the gnuplot script and its data here (default: a scratch directory, removed)");
  pl->add_option("--title", p->title, "a title over the figure");
  pl->callback([&action, p] { action = [p] { return plot(*p); }; });
}

}  // namespace grains::cli
