#include "tumblegrasp/synthesizer/c_interop.hpp"
#include "tumblegrasp/synthesizer/rigidization.hpp"
#include "tumblegrasp/synthesizer/sampled_reference.hpp"
#include "tumblegrasp/synthesizer/table.hpp"
#include "tumblegrasp/synthesizer/tumblegrasp_c.h"

#include <tumblegrasp/core/error.hpp>

#include <cmath>
#include <cstring>
#include <exception>
#include <limits>
#include <new>
#include <string>

using namespace tumblegrasp::synthesizer;

struct tg_table {
  Table table;
};

struct tg_selection {
  const tg_table* owner;
  Selection selection;
  ReferenceSample sample;
};

struct tg_synthesizer {
  RigidizationSynthesizer synth;
};

namespace {

void write_error(char* error, std::size_t size, const char* message) {
  if (error == nullptr || size == 0) return;
  std::strncpy(error, message, size - 1);
  error[size - 1] = '\0';
}

SampledReference to_reference(const tg_reference_desc& d, std::size_t nj) {
  SampledReference r;
  const auto n = static_cast<Eigen::Index>(d.num_samples);
  if (n == 0) return r;
  const auto j = static_cast<Eigen::Index>(nj);
  if (!d.t || !d.position_ge || !d.quaternion_ge_wxyz || !d.twist_ge || !d.q || !d.qd)
    throw tumblegrasp::Error("reference: num_samples > 0 but an array pointer is null");
  r.t = Eigen::Map<const Eigen::VectorXd>(d.t, n);
  r.position_ge = Eigen::Map<const Eigen::Matrix3Xd>(d.position_ge, 3, n);
  r.quaternion_ge_wxyz = Eigen::Map<const Eigen::Matrix4Xd>(d.quaternion_ge_wxyz, 4, n);
  r.twist_ge = Eigen::Map<const Matrix6Xd>(d.twist_ge, 6, n);
  r.q = Eigen::Map<const Eigen::MatrixXd>(d.q, j, n);
  r.qd = Eigen::Map<const Eigen::MatrixXd>(d.qd, j, n);
  return r;
}

}  // namespace

namespace tumblegrasp::synthesizer {
tg_table* make_c_table(Table&& table) {
  return new tg_table{std::move(table)};
}
const Table& table_of(const tg_table* handle) noexcept {
  return handle->table;
}
}  // namespace tumblegrasp::synthesizer

extern "C" {

const char* tg_status_string(int status) {
  if (status == TG_ERROR_OUT_OF_MEMORY) return "ErrorOutOfMemory";
  return to_string(static_cast<Result>(status));
}

void tg_table_options_default(tg_table_options* o) {
  if (!o) return;
  const TableOptions d;
  o->blend_multilinear = 0;
  o->blend_max_parameter_difference = d.blend_max_parameter_difference;
  o->coverage_radius = d.coverage_radius;
  o->max_distance = d.max_distance;
  o->max_key_norm = d.max_key_norm;
}

int tg_table_create(size_t key_dim, size_t num_joints, const tg_entry_desc* entries, size_t num_entries,
                    const tg_table_options* options, tg_table** out, char* error, size_t error_size) {
  if (!out || (!entries && num_entries > 0) || key_dim == 0 || num_joints == 0) {
    write_error(error, error_size, "tg_table_create: null output, null entries or zero key_dim/num_joints");
    return TG_ERROR_INVALID_INPUT;
  }
  *out = nullptr;
  try {
    KeySpec spec;
    if (key_dim != 3) {
      spec.names.clear();
      spec.units.clear();
      for (std::size_t d = 0; d < key_dim; ++d) {
        std::string name = "k";  // (not "k" + to_string: GCC 12 -O3 emits a false -Wrestrict there)
        name += std::to_string(d);
        spec.names.push_back(std::move(name));
        spec.units.push_back("SI");
      }
    }
    std::vector<Entry> v;
    v.reserve(num_entries);
    const auto nj = static_cast<Eigen::Index>(num_joints);
    for (std::size_t i = 0; i < num_entries; ++i) {
      const tg_entry_desc& d = entries[i];
      Entry e;
      if (!d.key) throw tumblegrasp::Error("entry " + std::to_string(i) + ": key is null");
      e.grid_index = d.grid_index;
      e.key = Eigen::Map<const Eigen::VectorXd>(d.key, static_cast<Eigen::Index>(key_dim));
      e.status = static_cast<EntryStatus>(d.status);
      e.seed = d.seed;
      e.cost = d.cost;
      e.max_constraint_violation = d.max_constraint_violation;
      e.solver_iterations = d.solver_iterations;
      e.phases = PhaseTimes{d.t_f1, d.t_f2, d.t_f3};
      e.approach = to_reference(d.approach, num_joints);
      e.tracking = to_reference(d.tracking, num_joints);
      e.rigidization.duration = d.t_f3;
      if (d.num_parameters > 0) {
        if (!d.q_start || !d.qd_start || !d.parameters)
          throw tumblegrasp::Error("entry " + std::to_string(i) + ": num_parameters > 0 but a plan array is null");
        const auto nb = static_cast<Eigen::Index>(d.num_parameters);
        e.rigidization.q_start = Eigen::Map<const Eigen::VectorXd>(d.q_start, nj);
        e.rigidization.qd_start = Eigen::Map<const Eigen::VectorXd>(d.qd_start, nj);
        e.rigidization.parameters =
            Eigen::Map<const Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>>(d.parameters, nj,
                                                                                                     nb);
      }
      v.push_back(std::move(e));
    }
    TableOptions opts;
    if (options) {
      opts.blend = options->blend_multilinear ? BlendMode::Multilinear : BlendMode::Nearest;
      opts.blend_max_parameter_difference = options->blend_max_parameter_difference;
      opts.coverage_radius = options->coverage_radius;
      opts.max_distance = options->max_distance;
      opts.max_key_norm = options->max_key_norm;
    }
    Table table(std::move(spec), std::move(v), std::move(opts));
    if (table.num_usable() > 0 && table.num_joints() != static_cast<int>(num_joints))
      throw tumblegrasp::Error("entries have " + std::to_string(table.num_joints()) +
                               " joints, num_joints = " + std::to_string(num_joints));
    *out = make_c_table(std::move(table));
    return TG_OK;
  } catch (const std::bad_alloc&) {
    write_error(error, error_size, "tg_table_create: out of memory");
    return TG_ERROR_OUT_OF_MEMORY;
  } catch (const std::exception& ex) {
    write_error(error, error_size, ex.what());
    return TG_ERROR_INVALID_INPUT;
  }
}

void tg_table_destroy(tg_table* table) {
  delete table;
}
size_t tg_table_size(const tg_table* t) {
  return t ? t->table.size() : 0;
}
size_t tg_table_key_dim(const tg_table* t) {
  return t ? t->table.key_size() : 0;
}
size_t tg_table_num_joints(const tg_table* t) {
  return t ? static_cast<size_t>(t->table.num_joints()) : 0;
}
int tg_table_is_grid(const tg_table* t) {
  return t && t->table.is_regular_grid() ? 1 : 0;
}

int tg_selection_create(const tg_table* table, tg_selection** out) {
  if (!table || !out) return TG_ERROR_INVALID_INPUT;
  *out = nullptr;
  try {
    *out = new tg_selection{table, table->table.make_selection(), make_reference_sample(table->table.num_joints())};
    return TG_OK;
  } catch (...) {
    return TG_ERROR_OUT_OF_MEMORY;
  }
}

void tg_selection_destroy(tg_selection* s) {
  delete s;
}

int tg_table_select(const tg_table* table, const double* key, tg_selection* s) {
  if (!table || !s || s->owner != table) return TG_ERROR_INVALID_INPUT;
  return static_cast<int>(table->table.select(key, s->selection));
}

int tg_selection_get_info(const tg_selection* s, tg_selection_info* out) {
  if (!s || !out || !s->selection.entry) return TG_ERROR_INVALID_INPUT;
  const Selection& sel = s->selection;
  out->entry_index = sel.index;
  out->grid_index = sel.entry->grid_index;
  out->distance = sel.distance;
  out->inside = sel.coverage == Coverage::Inside ? 1 : 0;
  out->blended = sel.blended ? 1 : 0;
  out->t_f1 = sel.entry->phases.t_f1;
  out->t_f2 = sel.entry->phases.t_f2;
  out->t_f3 = sel.entry->phases.t_f3;
  out->num_parameters = static_cast<size_t>(sel.plan().num_parameters());
  return TG_OK;
}

int tg_selection_reference(tg_selection* s, double t, double* position_ge, double* quaternion_ge_wxyz, double* twist_ge,
                           double* q, double* qd) {
  if (!s || !s->selection.entry) return TG_ERROR_INVALID_INPUT;
  const Result r = s->selection.entry->reference(t, s->sample);
  if (!is_ok(r)) return static_cast<int>(r);
  const ReferenceSample& x = s->sample;
  if (position_ge) std::memcpy(position_ge, x.position_ge.data(), 3 * sizeof(double));
  if (quaternion_ge_wxyz) std::memcpy(quaternion_ge_wxyz, x.quaternion_ge_wxyz.data(), 4 * sizeof(double));
  if (twist_ge) std::memcpy(twist_ge, x.twist_ge.data(), 6 * sizeof(double));
  if (q) std::memcpy(q, x.q.data(), static_cast<std::size_t>(x.q.size()) * sizeof(double));
  if (qd) std::memcpy(qd, x.qd.data(), static_cast<std::size_t>(x.qd.size()) * sizeof(double));
  return static_cast<int>(r);
}

int tg_synthesizer_create(size_t num_joints, size_t max_parameters, const double* q_min, const double* q_max,
                          const double* qd_max, const double* qdd_max, tg_synthesizer** out, char* error,
                          size_t error_size) {
  return tg_synthesizer_create_with(num_joints, max_parameters, q_min, q_max, qd_max, qdd_max, nullptr, out, error,
                                    error_size);
}

int tg_synthesizer_create_with(size_t num_joints, size_t max_parameters, const double* q_min, const double* q_max,
                               const double* qd_max, const double* qdd_max, const tg_synthesizer_options* options,
                               tg_synthesizer** out, char* error, size_t error_size) {
  if (!out || !q_min || !q_max || !qd_max) {
    write_error(error, error_size, "tg_synthesizer_create: null output or limit array");
    return TG_ERROR_INVALID_INPUT;
  }
  *out = nullptr;
  try {
    const auto n = static_cast<Eigen::Index>(num_joints);
    RigidizationConfig c;
    c.num_joints = static_cast<int>(num_joints);
    c.max_parameters = static_cast<int>(max_parameters);
    c.limits.q_min = Eigen::Map<const Eigen::VectorXd>(q_min, n);
    c.limits.q_max = Eigen::Map<const Eigen::VectorXd>(q_max, n);
    c.limits.qd_max = Eigen::Map<const Eigen::VectorXd>(qd_max, n);
    if (qdd_max) c.limits.qdd_max = Eigen::Map<const Eigen::VectorXd>(qdd_max, n);
    if (options) {
      c.clamp_to_limits = options->clamp_to_limits != 0;
      c.clamp_margin = options->clamp_margin;
    }
    *out = new tg_synthesizer{RigidizationSynthesizer(c)};
    return TG_OK;
  } catch (const std::bad_alloc&) {
    write_error(error, error_size, "tg_synthesizer_create: out of memory");
    return TG_ERROR_OUT_OF_MEMORY;
  } catch (const std::exception& ex) {
    write_error(error, error_size, ex.what());
    return TG_ERROR_INVALID_INPUT;
  }
}

void tg_synthesizer_destroy(tg_synthesizer* s) {
  delete s;
}

int tg_synthesizer_start(tg_synthesizer* s, const tg_selection* sel, const double* q0m, const double* qd0m, double t_ri,
                         tg_limit_violation* violation) {
  if (!s || !sel || !sel->selection.entry) return TG_ERROR_INVALID_INPUT;
  const Result r = s->synth.start(sel->selection.plan(), q0m, qd0m, t_ri);
  if (violation) {
    const LimitCheck& c = s->synth.limit_check();
    violation->num_violations = c.num_violations;
    violation->kind = static_cast<int>(c.first.kind);
    violation->joint = c.first.joint;
    violation->time = c.first.time;
    violation->peak_time = c.first.peak_time;
    violation->value = c.first.value;
    violation->limit = c.first.limit;
  }
  return static_cast<int>(r);
}

int tg_synthesizer_num_clamped(const tg_synthesizer* s) {
  return s ? s->synth.num_clamped() : -1;
}

int tg_synthesizer_evaluate(const tg_synthesizer* s, double t, double* q, double* qd, double* qdd) {
  if (!s) return TG_ERROR_INVALID_INPUT;
  return static_cast<int>(s->synth.evaluate(t, q, qd, qdd));
}

}  // extern "C"
