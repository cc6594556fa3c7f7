/* A C controller built against the installed tumblegrasp_c.h, compiled as C (C99, -pedantic,
 * warnings as errors): the header must be valid C, and the C ABI linkable from C. Builds a
 * one-entry table, selects its key, and checks the status codes and names. Exit 0 = pass. */
#include <math.h>
#include <stdio.h>
#include <string.h>

#include <tumblegrasp/synthesizer/tumblegrasp_c.h>

#define CHECK(cond)                                       \
  do {                                                    \
    if (!(cond)) {                                        \
      fprintf(stderr, "c_consumer: failed: %s\n", #cond); \
      return 1;                                           \
    }                                                     \
  } while (0)

int main(void) {
  double key[3] = {0.0, 0.0, 0.0};
  tg_entry_desc entry;
  tg_table* table = NULL;
  tg_selection* sel = NULL;
  tg_selection_info info;
  tg_table_options options;
  char err[256] = "";
  const double query[3] = {0.001, 0.0, 0.0};
  const double bad[3] = {NAN, 0.0, 0.0};

  CHECK(strcmp(tg_status_string(TG_OK), "Ok") == 0);
  memset(&entry, 0, sizeof entry);
  entry.grid_index = 0;
  entry.key = key;
  entry.status = TG_ENTRY_INFEASIBLE; /* an unusable entry needs no trajectory */
  entry.t_f1 = 15.0;
  entry.t_f2 = 18.5;
  entry.t_f3 = 5.0;
  /* A key of no dimension is refused with a message, never a crash. */
  CHECK(tg_table_create(0, 7, &entry, 1, NULL, &table, err, sizeof err) == TG_ERROR_INVALID_INPUT);
  CHECK(table == NULL && err[0] != '\0');

  tg_table_options_default(&options);
  CHECK(tg_table_create(3, 7, &entry, 1, &options, &table, err, sizeof err) == TG_OK);
  CHECK(tg_table_size(table) == 1 && tg_table_key_dim(table) == 3);
  CHECK(tg_selection_create(table, &sel) == TG_OK);
  CHECK(tg_table_select(table, query, sel) == TG_ERROR_NO_USABLE_ENTRY);
  CHECK(tg_table_select(table, bad, sel) == TG_ERROR_INVALID_INPUT);
  CHECK(tg_selection_get_info(sel, &info) == TG_ERROR_INVALID_INPUT);
  tg_selection_destroy(sel);
  tg_table_destroy(table);
  printf("c_consumer: the installed C header compiles as C and the C ABI links\n");
  return 0;
}
