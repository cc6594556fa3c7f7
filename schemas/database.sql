-- tumblegrasp planning database, schema version 4 (docs/database.md describes every field).
--
-- The file is identified by PRAGMA application_id = 0x54474442 ('TGDB') and versioned by
-- PRAGMA user_version; a reader refuses any other application id and any newer version.
-- This text is compiled into the database library; it is executed once, inside the
-- BEGIN IMMEDIATE transaction that creates the file.
--
-- Numeric arrays are BLOBs of IEEE-754 binary64 values in little-endian byte order
-- (entry.scalar_type = 'float64', entry.byte_order = 'little'), matrices column-major (one column
-- per sample, so each sample's values are contiguous), with their dimensions in explicit columns.
-- CHECK constraints tie every BLOB's length to those dimensions. REAL columns hold copies of
-- scalar fields for SQL queries and indexes; the exact values (SQLite stores -0.0 as 0 and NaN as
-- NULL) are in the `scalars` BLOB. Every row carries an FNV-1a 64 checksum of its exact solution
-- content (`checksum`) and one of its run statistics (`run_checksum`: wall times, host), which are
-- kept apart so that the same solution planned twice has the same content checksum.
--
-- Version 2 (from 1): the wall times moved from `scalars` (20 -> 16 values) to `run_stats`, with
-- `host` and `run_checksum`. Version 3 (from 2): `ms_best_kind` (the winning start's kind) and
-- `failure` (why an entry is not usable) in the entry table, the grid's tumble-rate limit
-- (meta 'grid.max_key_norm'). Version 4 (from 3): `failure_record` (the structured failure, a
-- JSON object; NULL for none), the last column of the entry table. A version-3 file is read as is
-- (every row with an empty record) and migrated in place by the first writer that opens it
-- (ALTER TABLE entry ADD COLUMN failure_record TEXT; PRAGMA user_version = 4): its rows stay valid,
-- their checksums unchanged. Versions 1 and 2 are refused with a message; re-plan them.

PRAGMA application_id = 1413956674;
PRAGMA user_version = 4;

-- Key/value metadata: scenario text, source and signature, code and schema versions, creation
-- time, global seed, and the checksum of all metadata (meta, scenario_file, grid_dimension,
-- dependency).
CREATE TABLE meta (
  key   TEXT PRIMARY KEY NOT NULL,
  value TEXT NOT NULL
) WITHOUT ROWID;

-- The model files named by the scenario (path as written in the scenario -> full text), so the
-- scenario can be rebuilt from the database alone.
CREATE TABLE scenario_file (
  path    TEXT PRIMARY KEY NOT NULL,
  content TEXT NOT NULL
) WITHOUT ROWID;

-- The planning grid: one row per key dimension. Node i of a dimension is
-- lower + i (upper - lower) / (count - 1) (lower alone if count = 1). Grid indices are row-major
-- over the dimensions in `dim` order (the last dimension varies fastest).
CREATE TABLE grid_dimension (
  dim   INTEGER PRIMARY KEY NOT NULL CHECK (dim >= 0),
  name  TEXT NOT NULL,
  unit  TEXT NOT NULL,
  lower REAL NOT NULL,
  upper REAL NOT NULL,
  count INTEGER NOT NULL CHECK (count >= 1),
  CHECK (upper >= lower),
  CHECK (count > 1 OR upper = lower)
);

-- Versions of the code and libraries that produced the entries (name -> version string).
CREATE TABLE dependency (
  name    TEXT PRIMARY KEY NOT NULL,
  version TEXT NOT NULL
) WITHOUT ROWID;

CREATE TABLE entry (
  grid_index INTEGER PRIMARY KEY NOT NULL CHECK (grid_index >= 0),
  status     INTEGER NOT NULL CHECK (status BETWEEN 0 AND 4),  -- synthesizer::EntryStatus
  seed       INTEGER NOT NULL,  -- uint64 seed stored as its int64 bit pattern
  key_dim    INTEGER NOT NULL CHECK (key_dim >= 1),
  key        BLOB NOT NULL CHECK (length(key) = 8 * key_dim),  -- key values (SI)

  -- Queryable copies (the exact values are in `scalars`).
  cost          REAL,  -- total cost (approach + rigidization), NULL if NaN
  max_violation REAL,  -- max constraint violation over phases, NULL if NaN
  wall_time_s   REAL,  -- whole entry, all starts (s); a run statistic (copy of run_stats[0])
  t_f1          REAL,  -- end of approach (s)
  t_f2          REAL,  -- end of tracking (s)
  t_f3          REAL,  -- rigidization duration (s)

  solver_iterations      INTEGER NOT NULL,
  approach_solver_status INTEGER NOT NULL,  -- raw Ipopt ApplicationReturnStatus
  approach_iterations    INTEGER NOT NULL,
  tracking_solver_status INTEGER NOT NULL,
  tracking_iterations    INTEGER NOT NULL,
  rigid_solver_status    INTEGER NOT NULL,
  rigid_iterations       INTEGER NOT NULL,
  ms_starts              INTEGER NOT NULL,  -- multi-start: starts attempted
  ms_feasible_starts     INTEGER NOT NULL,  -- starts that ended usable
  ms_best_start          INTEGER NOT NULL,  -- start that produced the stored solution (-1: none)
  ms_distinct_minima     INTEGER NOT NULL,  -- clusters of the usable starts' costs
  ms_best_kind           INTEGER NOT NULL CHECK (ms_best_kind BETWEEN -1 AND 4),  -- synthesizer::StartKind

  -- Array dimensions and encoding.
  n_joints     INTEGER NOT NULL CHECK (n_joints >= 0),
  n_approach   INTEGER NOT NULL CHECK (n_approach >= 0),    -- approach samples
  n_tracking   INTEGER NOT NULL CHECK (n_tracking >= 0),    -- tracking samples
  n_parameters INTEGER NOT NULL CHECK (n_parameters >= 0),  -- N_B
  scalar_type  TEXT NOT NULL CHECK (scalar_type = 'float64'),
  byte_order   TEXT NOT NULL CHECK (byte_order = 'little'),

  -- 16 values: cost, max_violation, then (cost, max_violation) of the approach, tracking and
  -- rigidization solves, target mass, target principal inertia (3), t_f1, t_f2, t_f3,
  -- rigidization duration.
  scalars BLOB NOT NULL CHECK (length(scalars) = 8 * 16),

  approach_t          BLOB NOT NULL CHECK (length(approach_t) = 8 * n_approach),
  approach_position   BLOB NOT NULL CHECK (length(approach_position) = 8 * 3 * n_approach),
  approach_quaternion BLOB NOT NULL CHECK (length(approach_quaternion) = 8 * 4 * n_approach),
  approach_twist      BLOB NOT NULL CHECK (length(approach_twist) = 8 * 6 * n_approach),
  approach_q          BLOB NOT NULL CHECK (length(approach_q) = 8 * n_joints * n_approach),
  approach_qd         BLOB NOT NULL CHECK (length(approach_qd) = 8 * n_joints * n_approach),
  tracking_t          BLOB NOT NULL CHECK (length(tracking_t) = 8 * n_tracking),
  tracking_position   BLOB NOT NULL CHECK (length(tracking_position) = 8 * 3 * n_tracking),
  tracking_quaternion BLOB NOT NULL CHECK (length(tracking_quaternion) = 8 * 4 * n_tracking),
  tracking_twist      BLOB NOT NULL CHECK (length(tracking_twist) = 8 * 6 * n_tracking),
  tracking_q          BLOB NOT NULL CHECK (length(tracking_q) = 8 * n_joints * n_tracking),
  tracking_qd         BLOB NOT NULL CHECK (length(tracking_qd) = 8 * n_joints * n_tracking),
  rigid_q_start       BLOB NOT NULL CHECK (length(rigid_q_start) = 8 * n_joints),
  rigid_qd_start      BLOB NOT NULL CHECK (length(rigid_qd_start) = 8 * n_joints),
  rigid_parameters    BLOB NOT NULL CHECK (length(rigid_parameters) = 8 * n_joints * n_parameters),

  failure TEXT NOT NULL,  -- why the entry is not usable (empty when usable); inside `checksum`

  checksum INTEGER NOT NULL,  -- FNV-1a 64 of the row's exact solution content (docs/database.md), as int64

  -- Run statistics, outside `checksum`: 4 float64 wall times (s) of the whole entry, the approach,
  -- tracking and rigidization; the planning host; FNV-1a 64 of (grid_index, run_stats, host).
  run_stats    BLOB NOT NULL CHECK (length(run_stats) = 8 * 4),
  host         TEXT NOT NULL,
  run_checksum INTEGER NOT NULL,

  failure_record TEXT
  -- Version 4: the structured failure (synthesizer::FailureRecord), NULL for none (usable entries,
  -- rows migrated from version 3): {"phase": "approach_recheck", "kind": "joint_velocity",
  -- "index": 3, "t": 7.35, "value": 1.52, "bound": 1.48, "solver_status": "", "constraint":
  -- "qd[3]"}, numbers as %.17g, NaN as null, +-inf as +-1e999. Inside `checksum` when not NULL.
  -- (The comment follows the column: SQLite's DROP COLUMN, which the tests use to make a version-3
  -- file, fails on this comment placed before it.)
);

CREATE INDEX entry_by_status ON entry (status);
CREATE INDEX entry_by_key ON entry (key);

-- What the generator remembers between runs (e.g. 'sweep.converged' = the content fingerprint of
-- the entries when its neighbour-consistency sweep last converged). Not part of the metadata or
-- of any entry's checksum: losing it costs only a repeated sweep; merge does not copy it.
CREATE TABLE run_state (
  key   TEXT PRIMARY KEY NOT NULL,
  value TEXT NOT NULL
) WITHOUT ROWID;
