/* C ABI of the tumblegrasp synthesizer, for C controllers and Simulink S-functions.
 *
 * Conventions: opaque handles; every function returns an int status (TG_OK = 0, positive warnings
 * with valid outputs, negative errors; the values equal tumblegrasp::synthesizer::Result); all
 * arrays are caller-owned, doubles, SI units (m, rad, s). Multi-sample arrays are sample-major:
 * sample k of a 3-vector is at [3k, 3k+2]. Matrices of joint parameters are joint-major: joint j,
 * parameter i at [j * num_parameters + i]. Frames and conventions are those of the C++ headers
 * (sampled_reference.hpp, entry.hpp, rigidization.hpp). Functions marked "real-time" never
 * allocate, block or throw; the others allocate and are for initialization. No exception crosses
 * this interface: construction errors return TG_ERROR_INVALID_INPUT and write a message. */
#ifndef TUMBLEGRASP_C_H
#define TUMBLEGRASP_C_H

#include <stddef.h>
#include <stdint.h>

#ifdef __cplusplus
extern "C" {
#endif

enum tg_status {
  TG_OK = 0,
  TG_FINISHED = 1,             /* evaluate: after the end of the phase, final rest state returned */
  TG_OUTSIDE_COVERAGE = 2,     /* select: outside the covered region, nearest usable entry returned */
  TG_ERROR_INVALID_INPUT = -1, /* NaN/inf, null pointer, wrong size, or a construction error */
  TG_ERROR_NOT_STARTED = -2,
  TG_ERROR_CAPACITY = -3,
  TG_ERROR_OUT_OF_RANGE = -4,
  TG_ERROR_NO_USABLE_ENTRY = -5,
  TG_ERROR_LIMIT_VIOLATION = -6,     /* trajectory built and evaluable, but leaves the joint limits */
  TG_ERROR_BEYOND_TUMBLE_LIMIT = -7, /* select: key norm above the database's tumble-rate limit */
  TG_ERROR_OUT_OF_MEMORY = -100
};

/* Entry status values (tumblegrasp::synthesizer::EntryStatus). */
enum tg_entry_status {
  TG_ENTRY_OPTIMAL = 0,
  TG_ENTRY_ACCEPTABLE = 1,
  TG_ENTRY_INFEASIBLE = 2,
  TG_ENTRY_SOLVER_FAILED = 3,
  TG_ENTRY_NOT_SOLVED = 4
};

typedef struct tg_table tg_table;
typedef struct tg_selection tg_selection;
typedef struct tg_synthesizer tg_synthesizer;

/* Samples of one reference phase (see sampled_reference.hpp). Arrays of num_samples rows. */
typedef struct tg_reference_desc {
  size_t num_samples;
  const double* t;                  /* s, maneuver time, strictly increasing */
  const double* position_ge;        /* 3 per sample, m, E in G expressed in G */
  const double* quaternion_ge_wxyz; /* 4 per sample, unit, [w x y z], sign-continuous */
  const double* twist_ge;           /* 6 per sample, [v (m/s); w (rad/s)] of E relative to G, in G */
  const double* q;                  /* num_joints per sample, rad */
  const double* qd;                 /* num_joints per sample, rad/s */
} tg_reference_desc;

/* One entry; pointers may be null (and counts 0) for entries that are not usable. */
typedef struct tg_entry_desc {
  int64_t grid_index;
  const double* key; /* key_dim values, SI (default: Target body rate in T, rad/s) */
  int32_t status;    /* enum tg_entry_status */
  uint64_t seed;
  double cost, max_constraint_violation;
  int32_t solver_iterations;
  double t_f1, t_f2, t_f3; /* s: end of approach, end of tracking (from maneuver start), rigidization duration */
  tg_reference_desc approach, tracking;
  size_t num_parameters;    /* N_B */
  const double* q_start;    /* num_joints, rad: planned state at the start of rigidization */
  const double* qd_start;   /* num_joints, rad/s */
  const double* parameters; /* num_joints * num_parameters, joint-major, rad */
} tg_entry_desc;

typedef struct tg_table_options {
  int blend_multilinear;                 /* 0: nearest (default), 1: multilinear blending on grids */
  double blend_max_parameter_difference; /* rad, rad/s; default 0.1 */
  double coverage_radius;                /* key units; NaN = automatic (default) */
  double max_distance;                   /* key units; default +inf */
  double max_key_norm;                   /* key units (unscaled norm); default +inf */
} tg_table_options;

typedef struct tg_selection_info {
  size_t entry_index;
  int64_t grid_index;
  double distance; /* key units */
  int inside;      /* 1 inside the covered region, 0 outside */
  int blended;     /* 1 if the rigidization plan is a blend of grid neighbours */
  double t_f1, t_f2, t_f3;
  size_t num_parameters;
} tg_selection_info;

typedef struct tg_limit_violation {
  int num_violations; /* (joint, kind) pairs beyond their limits; 0 = none */
  int kind;           /* 0 position, 1 velocity, 2 acceleration */
  int joint;          /* 0-based */
  double time;        /* s, caller's clock: first time the limit is exceeded (start of the excursion) */
  double peak_time;   /* s, time of the largest excess */
  double value;       /* at peak_time: rad, rad/s or rad/s^2 */
  double limit;       /* the bound value exceeds (signed) */
} tg_limit_violation;
/* The earliest-starting violation of the last start (see LimitCheck in rigidization.hpp). */

/* Name of a status code; never null. */
const char* tg_status_string(int status);

void tg_table_options_default(tg_table_options* options);

/* Builds a table from entries (copied). error (may be null) receives a message of at most
 * error_size - 1 characters on failure. key_dim: dimensions of the key (default key: 3). */
int tg_table_create(size_t key_dim, size_t num_joints, const tg_entry_desc* entries, size_t num_entries,
                    const tg_table_options* options, tg_table** out, char* error, size_t error_size);
void tg_table_destroy(tg_table* table);
size_t tg_table_size(const tg_table* table);
size_t tg_table_key_dim(const tg_table* table);
size_t tg_table_num_joints(const tg_table* table);
int tg_table_is_grid(const tg_table* table);

/* A selection with buffers sized for the table; the table must outlive it. */
int tg_selection_create(const tg_table* table, tg_selection** out);
void tg_selection_destroy(tg_selection* selection);

/* Real-time. key: key_dim values. Returns TG_OK, TG_OUTSIDE_COVERAGE or an error. */
int tg_table_select(const tg_table* table, const double* key, tg_selection* selection);
int tg_selection_get_info(const tg_selection* selection, tg_selection_info* out);
/* Real-time. Approach/tracking reference of the selected entry at maneuver time t (s). Any output
 * may be null: position_ge[3], quaternion_ge_wxyz[4], twist_ge[6], q[num_joints], qd[num_joints]. */
int tg_selection_reference(tg_selection* selection, double t, double* position_ge, double* quaternion_ge_wxyz,
                           double* twist_ge, double* q, double* qd);

/* Synthesizer with fixed capacity. q_min, q_max (rad), qd_max (rad/s): num_joints values each;
 * qdd_max (rad/s^2) may be null (not checked). Eq. 16 as derived (no clamp). */
int tg_synthesizer_create(size_t num_joints, size_t max_parameters, const double* q_min, const double* q_max,
                          const double* qd_max, const double* qdd_max, tg_synthesizer** out, char* error,
                          size_t error_size);

/* Options of tg_synthesizer_create_with beyond the limits. */
typedef struct tg_synthesizer_options {
  /* Nonzero: every control point after c_0 is clamped, per joint, into
   * [min(q0m, q_min + clamp_margin), max(q0m, q_max - clamp_margin)], so the reference stays inside
   * the position limits (RigidizationConfig::clamp_to_limits). */
  int clamp_to_limits;
  double clamp_margin; /* rad, finite, >= 0, at most half of every joint's range */
} tg_synthesizer_options;

/* tg_synthesizer_create with options (null: as tg_synthesizer_create). */
int tg_synthesizer_create_with(size_t num_joints, size_t max_parameters, const double* q_min, const double* q_max,
                               const double* qd_max, const double* qdd_max, const tg_synthesizer_options* options,
                               tg_synthesizer** out, char* error, size_t error_size);
/* Real-time. The control points the last start clamped (0 without the clamp); -1 for a null synthesizer. */
int tg_synthesizer_num_clamped(const tg_synthesizer* synthesizer);
void tg_synthesizer_destroy(tg_synthesizer* synthesizer);
/* Real-time. Eq. 16 from the selected plan and the measured state at t_ri (s). violation may be null. */
int tg_synthesizer_start(tg_synthesizer* synthesizer, const tg_selection* selection, const double* q0m,
                         const double* qd0m, double t_ri, tg_limit_violation* violation);
/* Real-time. q (rad), qd (rad/s), qdd (rad/s^2): num_joints values each, any may be null. */
int tg_synthesizer_evaluate(const tg_synthesizer* synthesizer, double t, double* q, double* qd, double* qdd);

#ifdef __cplusplus
}
#endif

#endif /* TUMBLEGRASP_C_H */
