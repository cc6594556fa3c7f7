/* The C ABI used from C (compiled as C11): build a 2 x 2 x 1 grid table from plain arrays, select,
 * read references, run Eq. 16 and evaluate; check values and status codes. Exit code 0 = pass. */
#include <tumblegrasp/synthesizer/tumblegrasp_c.h>

#include <math.h>
#include <stdio.h>
#include <string.h>

#define NJ 7
#define NB 6
#define NS 2

static int failures = 0;
#define CHECK(cond)                                                            \
  do {                                                                         \
    if (!(cond)) {                                                             \
      fprintf(stderr, "%s:%d: CHECK failed: %s\n", __FILE__, __LINE__, #cond); \
      ++failures;                                                              \
    }                                                                          \
  } while (0)

int main(void) {
  double keys[4][3] = {{0, 0, 0}, {0.01, 0, 0}, {0, 0.01, 0}, {0.01, 0.01, 0}};
  double t_app[NS] = {0.0, 15.0}, t_trk[NS] = {15.0, 18.5};
  double pos[3 * NS] = {0.3, 0.0, 0.5, 0.1, 0.0, 0.2};
  double quat[4 * NS] = {1, 0, 0, 0, 1, 0, 0, 0};
  double twist[6 * NS] = {0};
  double q[NJ * NS] = {0}, qd[NJ * NS] = {0};
  double q_start[NJ] = {0.1, 0.2, 0.3, 0.4, 0.5, 0.6, 0.7}, qd_start[NJ] = {0};
  double params[4][NJ * NB];
  tg_entry_desc entries[4];
  tg_table* table = NULL;
  tg_selection* sel = NULL;
  tg_synthesizer* syn = NULL;
  tg_selection_info info;
  tg_limit_violation v;
  char err[256] = "";
  double q_min[NJ], q_max[NJ], qd_max[NJ];
  double out_q[NJ], out_qd[NJ], out_qdd[NJ], p[3], qu[4], tw[6], rq[NJ], rqd[NJ];
  double q0m[NJ], qd0m[NJ];
  int i, j;

  /* two samples with the rate that makes the Hermite of position exact: (0.1-0.3)/15 etc. */
  twist[0] = twist[6] = (0.1 - 0.3) / 15.0;
  twist[2] = twist[8] = (0.2 - 0.5) / 15.0;
  for (j = 0; j < NJ; ++j) q[j] = q[NJ + j] = q_start[j];

  memset(entries, 0, sizeof entries);
  for (i = 0; i < 4; ++i) {
    for (j = 0; j < NJ * NB; ++j) params[i][j] = q_start[j / NB] + 0.01 * (j % NB) + 0.1 * i;
    entries[i].grid_index = i;
    entries[i].key = keys[i];
    entries[i].status = (i == 3) ? TG_ENTRY_INFEASIBLE : TG_ENTRY_OPTIMAL;
    entries[i].t_f1 = 15.0;
    entries[i].t_f2 = 18.5;
    entries[i].t_f3 = 5.0;
    entries[i].approach.num_samples = NS;
    entries[i].approach.t = t_app;
    entries[i].tracking.num_samples = NS;
    entries[i].tracking.t = t_trk;
    entries[i].approach.position_ge = entries[i].tracking.position_ge = pos;
    entries[i].approach.quaternion_ge_wxyz = entries[i].tracking.quaternion_ge_wxyz = quat;
    entries[i].approach.twist_ge = entries[i].tracking.twist_ge = twist;
    entries[i].approach.q = entries[i].tracking.q = q;
    entries[i].approach.qd = entries[i].tracking.qd = qd;
    entries[i].num_parameters = NB;
    entries[i].q_start = q_start;
    entries[i].qd_start = qd_start;
    entries[i].parameters = params[i];
  }
  CHECK(tg_table_create(3, NJ, entries, 4, NULL, &table, err, sizeof err) == TG_OK);
  if (!table) {
    fprintf(stderr, "tg_table_create: %s\n", err);
    return 1;
  }
  CHECK(tg_table_size(table) == 4);
  CHECK(tg_table_is_grid(table) == 1);
  CHECK(tg_selection_create(table, &sel) == TG_OK);

  {
    /* The nearest node (3) is infeasible: the nearest usable entry is returned, flagged outside the
     * covered region. The automatic radius of this full 2 x 2 x 1 grid is half a cell diagonal,
     * 0.5 * sqrt(0.01^2 + 0.01^2) = 0.00707; entry 1 is sqrt(0.001^2 + 0.0085^2) = 0.00856 away. */
    const double key[3] = {0.009, 0.0085, 0.0};
    CHECK(tg_table_select(table, key, sel) == TG_OUTSIDE_COVERAGE);
    CHECK(tg_selection_get_info(sel, &info) == TG_OK);
    CHECK(info.entry_index == 1); /* (0.01, 0, 0) is closer than (0, 0.01, 0) */
    CHECK(info.inside == 0);
    CHECK(fabs(info.distance - sqrt(0.001 * 0.001 + 0.0085 * 0.0085)) < 1e-15);
    CHECK(info.num_parameters == NB);
  }
  {
    const double key[3] = {NAN, 0.0, 0.0};
    CHECK(tg_table_select(table, key, sel) == TG_ERROR_INVALID_INPUT);
    CHECK(tg_selection_get_info(sel, &info) == TG_ERROR_INVALID_INPUT);
  }
  {
    const double key[3] = {0.002, 0.001, 0.0};
    CHECK(tg_table_select(table, key, sel) == TG_OK);
    CHECK(tg_selection_get_info(sel, &info) == TG_OK && info.entry_index == 0 && info.inside == 1);
  }
  CHECK(tg_selection_reference(sel, 7.5, p, qu, tw, rq, rqd) == TG_OK);
  CHECK(fabs(p[0] - 0.2) < 1e-12 && fabs(p[2] - 0.35) < 1e-12);
  CHECK(fabs(qu[0] - 1.0) < 1e-12);
  CHECK(tg_selection_reference(sel, 19.0, p, qu, tw, rq, rqd) == TG_ERROR_OUT_OF_RANGE);

  for (j = 0; j < NJ; ++j) {
    q_min[j] = -2.9;
    q_max[j] = 2.9;
    qd_max[j] = 1.5;
  }
  CHECK(tg_synthesizer_create(NJ, 3, q_min, q_max, qd_max, NULL, &syn, err, sizeof err) == TG_OK);
  CHECK(tg_synthesizer_evaluate(syn, 0.0, out_q, out_qd, out_qdd) == TG_ERROR_NOT_STARTED);
  for (j = 0; j < NJ; ++j) {
    q0m[j] = q_start[j] + 0.02;
    qd0m[j] = 0.01;
  }
  CHECK(tg_synthesizer_start(syn, sel, q0m, qd0m, 18.5, &v) == TG_ERROR_CAPACITY); /* capacity 3 < N_B */
  tg_synthesizer_destroy(syn);
  syn = NULL;
  CHECK(tg_synthesizer_create(NJ, 8, q_min, q_max, qd_max, NULL, &syn, err, sizeof err) == TG_OK);
  CHECK(tg_synthesizer_start(syn, sel, q0m, qd0m, 18.5, &v) == TG_OK);
  CHECK(v.num_violations == 0);
  CHECK(tg_synthesizer_evaluate(syn, 18.5, out_q, out_qd, out_qdd) == TG_OK);
  for (j = 0; j < NJ; ++j) {
    CHECK(fabs(out_q[j] - q0m[j]) < 1e-12);
    CHECK(fabs(out_qd[j] - qd0m[j]) < 1e-12);
  }
  CHECK(tg_synthesizer_evaluate(syn, 23.5, out_q, out_qd, NULL) == TG_OK);
  for (j = 0; j < NJ; ++j) {
    CHECK(fabs(out_q[j] - params[0][j * NB + NB - 1]) < 1e-12);
    CHECK(fabs(out_qd[j]) < 1e-12);
  }
  CHECK(tg_synthesizer_evaluate(syn, 24.0, out_q, out_qd, out_qdd) == TG_FINISHED);
  CHECK(tg_synthesizer_evaluate(syn, 18.0, out_q, out_qd, out_qdd) == TG_ERROR_OUT_OF_RANGE);

  /* A measured velocity beyond the limit is reported with joint and time. */
  qd0m[4] = 2.0;
  CHECK(tg_synthesizer_start(syn, sel, q0m, qd0m, 18.5, &v) == TG_ERROR_LIMIT_VIOLATION);
  CHECK(v.num_violations >= 1 && v.joint == 4 && v.kind == 1 && fabs(v.time - 18.5) < 1e-12);
  CHECK(strcmp(tg_status_string(TG_ERROR_LIMIT_VIOLATION), "ErrorLimitViolation") == 0);
  qd0m[4] = 0.01;

  /* Non-finite measured states and start times are refused with a code, and a refused start
     leaves nothing to evaluate (never a NaN trajectory). */
  CHECK(tg_synthesizer_start(syn, sel, q0m, qd0m, 18.5, &v) == TG_OK);
  qd0m[2] = NAN;
  CHECK(tg_synthesizer_start(syn, sel, q0m, qd0m, 18.5, &v) == TG_ERROR_INVALID_INPUT);
  CHECK(tg_synthesizer_evaluate(syn, 20.0, out_q, out_qd, out_qdd) == TG_ERROR_NOT_STARTED);
  qd0m[2] = INFINITY;
  CHECK(tg_synthesizer_start(syn, sel, q0m, qd0m, 18.5, &v) == TG_ERROR_INVALID_INPUT);
  qd0m[2] = 0.01;
  q0m[5] = -INFINITY;
  CHECK(tg_synthesizer_start(syn, sel, q0m, qd0m, 18.5, &v) == TG_ERROR_INVALID_INPUT);
  q0m[5] = NAN;
  CHECK(tg_synthesizer_start(syn, sel, q0m, qd0m, 18.5, &v) == TG_ERROR_INVALID_INPUT);
  q0m[5] = q_start[5] + 0.02;
  CHECK(tg_synthesizer_start(syn, sel, q0m, qd0m, NAN, &v) == TG_ERROR_INVALID_INPUT);
  CHECK(tg_synthesizer_start(syn, sel, q0m, qd0m, INFINITY, &v) == TG_ERROR_INVALID_INPUT);
  CHECK(tg_synthesizer_evaluate(syn, 20.0, out_q, out_qd, out_qdd) == TG_ERROR_NOT_STARTED);
  CHECK(tg_synthesizer_start(syn, sel, q0m, qd0m, 18.5, &v) == TG_OK);
  CHECK(tg_synthesizer_evaluate(syn, NAN, out_q, out_qd, out_qdd) == TG_ERROR_INVALID_INPUT);
  CHECK(tg_synthesizer_evaluate(syn, 20.0, out_q, out_qd, out_qdd) == TG_OK);
  for (j = 0; j < NJ; ++j) CHECK(isfinite(out_q[j]) && isfinite(out_qd[j]) && isfinite(out_qdd[j]));

  /* The clamp (tg_synthesizer_create_with): a grasp near joint 1's upper limit and moving towards it
     leaves the limit with Eq. 16 as derived; clamped, the reference stays inside at every sample. */
  {
    tg_synthesizer* plain = NULL;
    tg_synthesizer* clamped = NULL;
    tg_synthesizer* bad = NULL;
    tg_synthesizer_options opt;
    double t;
    int inside = 1;
    opt.clamp_to_limits = 1;
    opt.clamp_margin = 0.01;
    CHECK(tg_synthesizer_create_with(NJ, 8, q_min, q_max, qd_max, NULL, NULL, &plain, err, sizeof err) == TG_OK);
    CHECK(tg_synthesizer_create_with(NJ, 8, q_min, q_max, qd_max, NULL, &opt, &clamped, err, sizeof err) == TG_OK);
    q0m[0] = 2.85;
    qd0m[0] = 0.5;
    CHECK(tg_synthesizer_start(plain, sel, q0m, qd0m, 18.5, &v) == TG_ERROR_LIMIT_VIOLATION);
    CHECK(v.joint == 0 && v.kind == 0);
    CHECK(tg_synthesizer_num_clamped(plain) == 0);
    CHECK(tg_synthesizer_start(clamped, sel, q0m, qd0m, 18.5, &v) == TG_OK);
    CHECK(v.num_violations == 0);
    CHECK(tg_synthesizer_num_clamped(clamped) > 0);
    for (t = 18.5; t <= 23.5; t += 0.005) {
      CHECK(tg_synthesizer_evaluate(clamped, t, out_q, out_qd, NULL) == TG_OK);
      for (j = 0; j < NJ; ++j) inside = inside && out_q[j] <= q_max[j] && out_q[j] >= q_min[j];
    }
    CHECK(inside);
    CHECK(tg_synthesizer_num_clamped(NULL) == -1);
    q0m[0] = q_start[0] + 0.02;
    qd0m[0] = 0.01;
    opt.clamp_margin = 3.0; /* more than half of the 5.8 rad range */
    CHECK(tg_synthesizer_create_with(NJ, 8, q_min, q_max, qd_max, NULL, &opt, &bad, err, sizeof err) ==
          TG_ERROR_INVALID_INPUT);
    CHECK(bad == NULL && strstr(err, "clamp_margin") != NULL);
    tg_synthesizer_destroy(plain);
    tg_synthesizer_destroy(clamped);
  }

  /* Construction errors come back as codes with a message, never as exceptions. */
  entries[2].parameters = NULL;
  {
    tg_table* bad = NULL;
    CHECK(tg_table_create(3, NJ, entries, 4, NULL, &bad, err, sizeof err) == TG_ERROR_INVALID_INPUT);
    CHECK(bad == NULL && strstr(err, "entry 2") != NULL);
  }
  q_min[0] = 5.0;
  {
    tg_synthesizer* bad = NULL;
    CHECK(tg_synthesizer_create(NJ, 8, q_min, q_max, qd_max, NULL, &bad, err, sizeof err) == TG_ERROR_INVALID_INPUT);
    CHECK(bad == NULL && strstr(err, "q_min") != NULL);
  }

  tg_synthesizer_destroy(syn);
  tg_selection_destroy(sel);
  tg_table_destroy(table);
  if (failures)
    fprintf(stderr, "%d check(s) failed\n", failures);
  else
    printf("c_api_test: all checks passed\n");
  return failures ? 1 : 0;
}
