// The campaign store's tables, indexes and views (SQL), kept apart from the code that uses them.
#include "campaign/store_schema.hpp"

namespace grains::campaign {

// Schema version 1. Times are Unix seconds (REAL): datetime(started_at, 'unixepoch').
extern const char* const kStoreSchemaSql = R"SQL(
CREATE TABLE IF NOT EXISTS meta(
  key   TEXT PRIMARY KEY,
  value TEXT NOT NULL
);
CREATE TABLE IF NOT EXISTS campaigns(
  name         TEXT PRIMARY KEY,
  spec         TEXT NOT NULL,   -- the normalised campaign JSON, base scene inlined
  code_version TEXT NOT NULL,   -- grains version of the last campaign process that registered it
  created_at   REAL NOT NULL,
  updated_at   REAL NOT NULL
);
CREATE TABLE IF NOT EXISTS state_points(
  state_point_id TEXT PRIMARY KEY,  -- hash of the scene without particles.seed
  scene          TEXT NOT NULL,     -- that scene (canonical JSON)
  parameters     TEXT NOT NULL      -- {"axis path": value} of the grid point
);
CREATE TABLE IF NOT EXISTS jobs(
  job_id         TEXT PRIMARY KEY,  -- hash of the canonical scene (its state point's scene with its seed)
  state_point_id TEXT NOT NULL REFERENCES state_points,
  seed           INTEGER NOT NULL,
  state          TEXT NOT NULL DEFAULT 'pending' CHECK (state IN ('pending', 'running', 'done', 'failed')),
  attempts       INTEGER NOT NULL DEFAULT 0,  -- runs that ended done or failed (interruptions do not count)
  owner_host     TEXT,                        -- the campaign process holding it while running
  owner_pid      INTEGER,
  owner_start    TEXT,
  child_pid      INTEGER,
  created_at     REAL NOT NULL,
  started_at     REAL,                        -- first start
  ended_at       REAL,                        -- end of the last run that ended done or failed
  host           TEXT,                        -- host of the last run
  code_version   TEXT,                        -- grains version that produced the result
  error          TEXT                         -- error of the last failed run (stderr tail)
);
CREATE INDEX IF NOT EXISTS jobs_by_state ON jobs(state);
CREATE INDEX IF NOT EXISTS jobs_by_state_point ON jobs(state_point_id, seed);
CREATE INDEX IF NOT EXISTS jobs_state_by_id ON jobs(job_id, state);
CREATE TABLE IF NOT EXISTS campaign_jobs(
  campaign TEXT NOT NULL REFERENCES campaigns(name),
  job_id   TEXT NOT NULL REFERENCES jobs,
  position INTEGER NOT NULL,  -- run order
  PRIMARY KEY (campaign, job_id)
) WITHOUT ROWID;
CREATE INDEX IF NOT EXISTS campaign_jobs_by_position ON campaign_jobs(campaign, position);
CREATE TABLE IF NOT EXISTS job_runs(
  job_id     TEXT NOT NULL REFERENCES jobs,
  run        INTEGER NOT NULL,  -- 1, 2, ... for each start of the job's process
  resumed    INTEGER NOT NULL,  -- 1: continued from the job's checkpoint
  host       TEXT NOT NULL,
  runner_pid INTEGER NOT NULL,  -- the campaign process
  child_pid  INTEGER,           -- the grains run process
  started_at REAL NOT NULL,
  ended_at   REAL,
  outcome    TEXT NOT NULL CHECK (outcome IN ('running', 'done', 'failed', 'interrupted', 'abandoned', 'checkpoint_refused')),
  exit_code  INTEGER,           -- exit status, or -N for signal N
  error      TEXT,
  PRIMARY KEY (job_id, run)
) WITHOUT ROWID;
CREATE INDEX IF NOT EXISTS job_runs_by_outcome ON job_runs(outcome);
CREATE TABLE IF NOT EXISTS results(
  job_id             TEXT NOT NULL REFERENCES jobs,
  quantity           TEXT NOT NULL,   -- every object with a "mean" in summary.json
  mean               REAL,
  stderr             REAL,
  effective_samples  REAL,
  correlation_strain REAL,
  converged          INTEGER,
  derived            INTEGER NOT NULL DEFAULT 0,  -- 1: computed by the store, not by the run
  PRIMARY KEY (job_id, quantity)
) WITHOUT ROWID;
CREATE INDEX IF NOT EXISTS results_by_quantity ON results(quantity);
CREATE TABLE IF NOT EXISTS job_summaries(
  job_id               TEXT PRIMARY KEY REFERENCES jobs,
  outcome              TEXT,   -- completed, target_error_reached, max_strain_reached, arrested
  n_particles          INTEGER,
  steps                INTEGER,
  samples              INTEGER,
  strain               REAL,
  wall_seconds         REAL,
  cpu_seconds          REAL,
  prepare_wall_seconds REAL,
  steps_per_second     REAL,
  neighbor_builds      INTEGER,
  threads              INTEGER,
  resumes              INTEGER,  -- times the run continued from a checkpoint
  measured_strain      REAL,
  code_version         TEXT,
  summary              TEXT NOT NULL  -- summary.json as the run wrote it
);
CREATE TABLE IF NOT EXISTS timeseries(
  job_id TEXT NOT NULL REFERENCES jobs,
  row    INTEGER NOT NULL,  -- row of timeseries.csv (0 = first data row)
  PRIMARY KEY (job_id, row)
) WITHOUT ROWID;
-- Banding profiles (scene observables.profiles): one row per sample and slab of the job's
-- profiles_y.csv / profiles_z.csv, kept like its time series (store.timeseries).
CREATE TABLE IF NOT EXISTS profiles(
  job_id          TEXT NOT NULL REFERENCES jobs,
  axis            TEXT NOT NULL,     -- y | z: the slab normal
  row             INTEGER NOT NULL,  -- row of profiles_<axis>.csv (0 = first data row)
  step            INTEGER,
  strain          REAL,
  measured        INTEGER,
  bin             INTEGER,
  position        REAL,
  count           INTEGER,
  phi             REAL,
  velocity_x      REAL,
  shear_rate      REAL,
  inertial_number REAL,
  sigma_xy        REAL,
  sigma_yy        REAL,
  PRIMARY KEY (job_id, axis, row)
) WITHOUT ROWID;

-- Campaigns run on a cluster (campaign/slurm.hpp): each sbatch job array, and which jobs each
-- of its tasks runs. While a task holds a job, the job is running with owner_host
-- 'slurm:<array job id>_<task>', owner_pid the array job id and owner_start the task index.
CREATE TABLE IF NOT EXISTS slurm_submissions(
  submission   INTEGER PRIMARY KEY,  -- 1, 2, ... in the order of submission
  campaign     TEXT NOT NULL,
  array_job_id INTEGER,              -- sbatch's job id (NULL until sbatch answered)
  tasks        INTEGER NOT NULL,     -- array indices 0 .. tasks - 1
  jobs         INTEGER NOT NULL,
  script       TEXT NOT NULL,        -- the batch script's path
  submitted_at REAL NOT NULL
);
CREATE TABLE IF NOT EXISTS slurm_tasks(
  submission INTEGER NOT NULL REFERENCES slurm_submissions,
  job_id     TEXT NOT NULL REFERENCES jobs,
  task       INTEGER NOT NULL,       -- SLURM_ARRAY_TASK_ID
  PRIMARY KEY (submission, job_id)
) WITHOUT ROWID;

-- Each job's scene, complete.
CREATE VIEW IF NOT EXISTS job_scenes AS
  SELECT j.job_id, json_set(sp.scene, '$.particles.seed', j.seed) AS scene
  FROM jobs j JOIN state_points sp USING (state_point_id);
-- One row per job and quantity, with the job's grid point.
CREATE VIEW IF NOT EXISTS job_results AS
  SELECT j.job_id, j.state_point_id, sp.parameters, j.seed, r.quantity, r.mean, r.stderr,
         r.effective_samples, r.correlation_strain, r.converged, r.derived
  FROM results r JOIN jobs j USING (job_id) JOIN state_points sp USING (state_point_id);
-- Averages over the realisations (seeds) of each state point: mean of the job means, n, and the
-- standard error by both rules of campaign/ensemble.hpp: stderr = the scatter across realisations
-- (sample standard deviation / sqrt(n); NULL for n = 1), stderr_larger = max(that, sqrt(sum of
-- the job errors squared) / n), the rule `grains query --ensemble` and `grains analyse` use by
-- default. (Dropped and made again when a store is opened for writing, so older stores get it.)
DROP VIEW IF EXISTS ensemble;
CREATE VIEW ensemble AS
  WITH m AS (
    SELECT j.state_point_id, r.quantity, count(r.mean) AS n, avg(r.mean) AS mean,
           sqrt(total(coalesce(r.stderr, 0) * coalesce(r.stderr, 0))) / count(r.mean) AS within
    FROM results r JOIN jobs j USING (job_id)
    WHERE r.mean IS NOT NULL
    GROUP BY j.state_point_id, r.quantity)
  SELECT state_point_id, parameters, quantity, n, mean, stderr,
         max(coalesce(stderr, 0), within) AS stderr_larger
  FROM (
    SELECT m.state_point_id, sp.parameters, m.quantity, m.n, m.mean, m.within,
           CASE WHEN m.n > 1 THEN
             sqrt(sum((r.mean - m.mean) * (r.mean - m.mean)) / (m.n - 1) / m.n) END AS stderr
    FROM m JOIN state_points sp USING (state_point_id)
           JOIN jobs j ON j.state_point_id = m.state_point_id
           JOIN results r ON r.job_id = j.job_id AND r.quantity = m.quantity AND r.mean IS NOT NULL
    GROUP BY m.state_point_id, m.quantity);
-- Job counts per campaign and state.
CREATE VIEW IF NOT EXISTS campaign_status AS
  SELECT c.campaign, j.state, count(*) AS jobs
  FROM campaign_jobs c JOIN jobs j USING (job_id)
  GROUP BY c.campaign, j.state;
)SQL";

}  // namespace grains::campaign
