#pragma once
/// \file
/// C++-side bridge for components that create C handles from C++ objects (the database's C loader
/// wraps a loaded Table this way, so its C function is a thin wrapper).

#include "tumblegrasp/synthesizer/table.hpp"
#include "tumblegrasp/synthesizer/tumblegrasp_c.h"

namespace tumblegrasp::synthesizer {

/// Moves `table` into a new C handle (release with tg_table_destroy). Throws std::bad_alloc only.
tg_table* make_c_table(Table&& table);

/// The C++ table behind a handle.
const Table& table_of(const tg_table* handle) noexcept;

}  // namespace tumblegrasp::synthesizer
