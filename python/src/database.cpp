// tumblegrasp.Database: a checked database::Reader loaded into a synthesizer Table, with the
// stored scenario rebuilt (for poses and joint limits) and the Table's real-time lookup.
#include <cmath>
#include <limits>

#include "bindings.hpp"
#include "tumblegrasp/core/error.hpp"

namespace tumblegrasp::python {
namespace {

std::shared_ptr<DatabaseHandle> open_database(const std::string& path) {
  const database::Reader reader(path);
  auto h = std::make_shared<DatabaseHandle>(DatabaseHandle{
      path, reader.metadata(), reader.progress(), reader.content_fingerprint(), reader.load_table(), nullptr, {}, {}});
  h->scenario = stored_scenario(h->metadata, path);
  for (std::size_t i = 0; i < h->table.size(); ++i) h->slots.push_back(std::make_shared<TrajectorySlot>());
  h->selection = h->table.make_selection();
  return h;
}

EntryHandle entry_at(const std::shared_ptr<DatabaseHandle>& db, std::size_t index) {
  EntryHandle e;
  e.owner = db;
  e.entry = &db->table.entries()[index];
  e.scenario = db->scenario;
  e.slot = db->slots[index];
  return e;
}

// The Table's select() for `key`; errors raise tumblegrasp.Error with the lookup's reason.
EntryHandle lookup(const std::shared_ptr<DatabaseHandle>& db, py::handle key_obj) {
  const std::vector<double> key = read_vector(key_obj, static_cast<long>(db->table.key_size()), "lookup: key");
  for (std::size_t i = 0; i < key.size(); ++i)
    if (!std::isfinite(key[i]))
      throw Error("lookup: key[" + std::to_string(i) + "] is " + std::to_string(key[i]) + "; expected finite values (" +
                      db->metadata.grid.key_spec.units[i] + ")",
                  ErrorKind::Usage);
  sy::Selection& sel = db->selection;
  const sy::Result r = db->table.select(key.data(), sel);
  if (r == sy::Result::ErrorBeyondTumbleLimit)
    throw Error(db->path + ": the key's norm exceeds the tumble-rate limit the database was planned for (" +
                    std::to_string(db->metadata.grid.max_key_norm) + " rad/s): " + sy::to_string(r),
                ErrorKind::Data);
  if (!sy::is_ok(r)) throw Error(db->path + ": no usable entry for the key: " + sy::to_string(r), ErrorKind::Data);
  EntryHandle e = entry_at(db, sel.index);
  e.lookup_result = sy::to_string(r);
  e.distance = sel.distance;
  e.coverage = sel.coverage == sy::Coverage::Inside ? "inside" : "outside";
  return e;
}

py::dict info(const DatabaseHandle& db) {
  const database::Metadata& m = db.metadata;
  py::dict grid;
  grid["key_names"] = m.grid.key_spec.names;
  grid["key_units"] = m.grid.key_spec.units;
  grid["lower"] = m.grid.lower;
  grid["upper"] = m.grid.upper;
  grid["counts"] = m.grid.counts;
  grid["size"] = m.grid.size();
  grid["max_key_norm"] = m.grid.max_key_norm;
  py::dict d;
  d["path"] = db.path;
  d["schema_version"] = m.schema_version;
  d["code_version"] = m.code_version;
  d["created_utc"] = m.created_utc;
  d["global_seed"] = m.global_seed;
  d["dependencies"] = m.dependencies;
  d["scenario"] = py::dict(py::arg("name") = db.scenario->scenario.name, py::arg("source") = m.scenario.source,
                           py::arg("signature") = m.scenario.signature);
  d["grid"] = grid;
  d["entries"] = db.table.size();
  d["usable"] = db.table.num_usable();
  d["content_fingerprint"] = db.fingerprint;
  d["regular_grid"] = db.table.is_regular_grid();
  d["coverage_radius"] = db.table.coverage_radius();
  return d;
}

py::dict coverage(const DatabaseHandle& db) {
  const database::Progress& p = db.progress;
  auto part = [](const std::vector<std::int64_t>& v) {
    return py::dict(py::arg("count") = v.size(), py::arg("indices") = v,
                    py::arg("ranges") = database::format_ranges(v));
  };
  py::dict d;
  d["grid_size"] = p.grid_size;
  d["in_range"] = p.grid_size - static_cast<std::int64_t>(p.out_of_range.size());
  d["usable"] = part(p.done);
  d["failed"] = part(p.failed);
  d["missing"] = part(p.missing);
  d["out_of_range"] = part(p.out_of_range);
  return d;
}

}  // namespace

void bind_database(py::module_& m) {
  using D = DatabaseHandle;
  py::class_<D, std::shared_ptr<D>>(m, "Database",
                                    "A tumblegrasp database opened read-only with the full checks of the C++ Reader "
                                    "(identity, schema version, quick_check, checksums), its entries loaded into the "
                                    "synthesizer's Table. Keys are SI (default: the Target's body rate in T, rad/s).")
      .def(py::init(&open_database), py::arg("path"),
           "Opens `path`; raises tumblegrasp.Error (kind 'no_input' for a missing file, 'data' for anything else "
           "wrong) with the C++ message, which starts with the file name.")
      .def_property_readonly("path", [](const D& d) { return d.path; })
      .def("info", &info, "Metadata: schema and code versions, scenario name/signature, grid, entry counts.")
      .def("coverage", &coverage,
           "Progress against the grid (as `tumblegrasp db coverage`): usable, failed, missing and out-of-range grid "
           "indices, each with count, indices and compact ranges.")
      .def_property_readonly(
          "scenario", [](const D& d) { return std::const_pointer_cast<ScenarioHandle>(d.scenario); },
          "The stored scenario, rebuilt.")
      .def("__len__", [](const D& d) { return d.table.size(); })
      .def(
          "entries",
          [](const std::shared_ptr<D>& d) {
            std::vector<EntryHandle> out;
            for (std::size_t i = 0; i < d->table.size(); ++i) out.push_back(entry_at(d, i));
            return out;
          },
          "Every stored entry (usable or not), in ascending grid index.")
      .def(
          "entry",
          [](const std::shared_ptr<D>& d, std::int64_t grid_index) {
            for (std::size_t i = 0; i < d->table.size(); ++i)
              if (d->table.entries()[i].grid_index == grid_index) return entry_at(d, i);
            throw Error(d->path + ": no entry with grid_index " + std::to_string(grid_index), ErrorKind::Data);
          },
          py::arg("grid_index"), "The entry stored at `grid_index`; raises tumblegrasp.Error if there is none.")
      .def("lookup", &lookup, py::arg("key"),
           "The nearest usable entry for `key` (a sequence or 1-D array of the key's size), as the controller's "
           "lookup (Table.select): Entry.lookup_result is 'Ok' or 'OutsideCoverage' (nearest usable entry "
           "returned). Raises ValueError for a wrong size, tumblegrasp.Error for a non-finite key, a key beyond the "
           "tumble-rate limit or no usable entry.");
}

}  // namespace tumblegrasp::python
