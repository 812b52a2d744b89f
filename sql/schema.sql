-- sql/schema.sql: the current schema of meshtuned's SQLite database (schema version 6).
--
-- One source of truth: the Makefile embeds this file in daemon/store.c, which runs it on a fresh
-- database. An existing database at an older version is brought here by the ordered deltas in
-- store.c's upgrades[] instead; whoever changes this file appends the matching delta there.
-- Only DDL belongs here: connection settings (WAL, synchronous, foreign keys) are store.c's.
--
-- Times are UTC ISO 8601 text with milliseconds ("2025-01-31T12:00:00.123Z"). JSON columns hold
-- compact JSON text written by the store; the store re-validates everything it reads.

-- Every geometry a job named, by the SHA-256 of its bytes: identical content is stored once, and
-- the hash is what the clone key and the history are keyed on.
CREATE TABLE geometries (
    hash    TEXT PRIMARY KEY CHECK (length(hash) = 64), -- sha256 hex (lowercase) of content
    format  TEXT NOT NULL,   -- geo, step, brep, iges, in2d, msh (the adapters decide which exist)
    size    INTEGER NOT NULL CHECK (size >= 0),         -- length(content), kept for listings
    content BLOB NOT NULL,
    created TEXT NOT NULL DEFAULT (strftime('%Y-%m-%dT%H:%M:%fZ', 'now'))
);

-- Every mesh ever made (or attempted), shared by all jobs and projects. clone_key is
-- sha256(geometry hash, adapter, mesher version, canonical parameter values) (daemon/clone_key.h):
-- what determines the mesh and nothing else, so weights and typical values are not in it and a
-- cached evaluation is re-scored from its raw statistics. Failed attempts are kept with their
-- reason so a parameter set that crashes the mesher is not tried again.
CREATE TABLE evaluations (
    id             INTEGER PRIMARY KEY,
    clone_key      TEXT NOT NULL UNIQUE CHECK (length(clone_key) = 64),
    geometry_hash  TEXT NOT NULL REFERENCES geometries(hash),
    adapter        TEXT NOT NULL,
    mesher_version TEXT NOT NULL,
    params         TEXT NOT NULL,   -- canonical JSON object name -> number, fixed + variable
    status         TEXT NOT NULL CHECK (status IN ('ok', 'failed')),
    reason         TEXT,            -- why it failed; NULL when ok
    stats          TEXT,            -- metric_stats JSON (mesh/metric_json.h); NULL when failed
    mesh_ms        REAL,            -- wall time of the mesher, as the worker measured it
    score_ms       REAL,            -- wall time of metric_measure
    created        TEXT NOT NULL DEFAULT (strftime('%Y-%m-%dT%H:%M:%fZ', 'now')),
    first_job      INTEGER REFERENCES jobs(id) ON DELETE SET NULL, -- the job that meshed it
    -- sha256 of the mesh as scored (adapters/PROTOCOL.md): equal for parameter sets that give
    -- the same mesh, so convergence can count distinct meshes; NULL when the worker gave none.
    mesh_sha256    TEXT CHECK (mesh_sha256 IS NULL OR length(mesh_sha256) = 64),
    CHECK ((status = 'ok' AND stats IS NOT NULL AND reason IS NULL)
           OR (status = 'failed' AND stats IS NULL AND reason IS NOT NULL))
);
-- history.query: evaluations of one geometry with one adapter, newest first.
CREATE INDEX evaluations_by_geometry ON evaluations(geometry_hash, adapter, id);

-- Optimization jobs. spec is the normalized job specification as the daemon accepted it (what a
-- resumed job is rebuilt from); checkpoint is the GA state after the last complete generation,
-- written together with generation/best_eval/best_score in one transaction: the state without
-- its history (ga_to_json_head), whose entries are rows of job_ga_history, or, as checkpoints
-- were written before schema version 6, the whole state (ga_to_json) with no rows.
CREATE TABLE jobs (
    id            INTEGER PRIMARY KEY,
    project       TEXT NOT NULL,
    state         TEXT NOT NULL DEFAULT 'queued'
                  CHECK (state IN ('queued', 'running', 'done', 'failed', 'cancelled')),
    priority      INTEGER NOT NULL DEFAULT 0,   -- higher runs first
    spec          TEXT NOT NULL,
    geometry_hash TEXT NOT NULL REFERENCES geometries(hash),
    adapter       TEXT NOT NULL,
    checkpoint    TEXT,                         -- NULL until the first generation completes
    generation    INTEGER NOT NULL DEFAULT 0,   -- generations complete at the checkpoint
    best_eval     INTEGER REFERENCES evaluations(id),
    best_score    REAL,                         -- under the job's own metric settings
    default_eval  INTEGER REFERENCES evaluations(id), -- the adapter's default parameters
    default_score REAL,
    best_mesh     BLOB,                         -- MSH 4.1 of best_eval, written at the end
    default_mesh  BLOB,                         -- MSH 4.1 of default_eval when this job meshed it
    stop_reason   TEXT,                         -- why the GA stopped (done jobs)
    error         TEXT,                         -- why the job failed (failed jobs)
    -- Counts of the job's trajectory rows, kept by the store in the transaction that adds a
    -- row, so reading a job's progress costs one row however long the job has run.
    evaluations   INTEGER NOT NULL DEFAULT 0,   -- job_evals rows
    clones        INTEGER NOT NULL DEFAULT 0,   -- ... with clone = 1
    failures      INTEGER NOT NULL DEFAULT 0,   -- ... whose evaluation failed
    -- What the job learnt from: the evaluations of its geometry, adapter and mesher version with
    -- id < history_before (those stored before the job was created, so a restarted job learns
    -- the same), of which `observed` fitted its space and were told to the optimizer.
    history_before INTEGER,                     -- NULL: a job from before schema version 4
    observed      INTEGER NOT NULL DEFAULT 0,
    -- When the job first ran and when it ended (NULL until then), and the candidates its GA
    -- recognised as repeats (history or sibling clones, which have no job_evals row), as of
    -- its last checkpoint: what job.get reports once the scheduler no longer holds the job.
    started       TEXT,
    finished      TEXT,
    ga_clones     INTEGER NOT NULL DEFAULT 0,
    -- How many job_ga_history rows the checkpoint has (its "history_length").
    checkpoint_history INTEGER NOT NULL DEFAULT 0 CHECK (checkpoint_history >= 0),
    created       TEXT NOT NULL DEFAULT (strftime('%Y-%m-%dT%H:%M:%fZ', 'now')),
    updated       TEXT NOT NULL DEFAULT (strftime('%Y-%m-%dT%H:%M:%fZ', 'now'))
);
CREATE INDEX jobs_by_project ON jobs(project, state);
CREATE INDEX jobs_by_state ON jobs(state);

-- Each job's trajectory, one row per candidate the job was told about, in the order it was
-- told: progress and plots read it, and a resumed job replays it. clone = 1 when the evaluation
-- came from the cache (made earlier by this or another job) rather than meshed for this row.
CREATE TABLE job_evals (
    job_id     INTEGER NOT NULL REFERENCES jobs(id) ON DELETE CASCADE,
    seq        INTEGER NOT NULL CHECK (seq >= 0),
    generation INTEGER NOT NULL CHECK (generation >= 0),
    eval_id    INTEGER NOT NULL REFERENCES evaluations(id),
    clone      INTEGER NOT NULL CHECK (clone IN (0, 1)),
    score      REAL,                            -- under the job's weights; NULL when failed
    PRIMARY KEY (job_id, seq)
) WITHOUT ROWID;
-- history.query counts how many job rows used each evaluation.
CREATE INDEX job_evals_by_eval ON job_evals(eval_id);

-- The history entries of each job's checkpoint (ga_history_json: one parameter set the GA was
-- told, its score, flags and mesh hash), seq 0, 1, ... in the GA's order. The history grows with
-- the job and changes only by appending (and by an observation losing its flag once repeated),
-- so a checkpoint appends the entries new since the one before, in the same transaction,
-- instead of rewriting them all: what a checkpoint costs is what changed, not the job's age.
CREATE TABLE job_ga_history (
    job_id INTEGER NOT NULL REFERENCES jobs(id) ON DELETE CASCADE,
    seq    INTEGER NOT NULL CHECK (seq >= 0),
    entry  TEXT NOT NULL,                           -- compact JSON object
    PRIMARY KEY (job_id, seq)
) WITHOUT ROWID;
