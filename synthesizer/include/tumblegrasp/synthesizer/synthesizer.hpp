#pragma once
/// \file
/// Umbrella header of the real-time synthesizer: trajectory representation, entries, table lookup,
/// rigidization synthesis (Eq. 16). Link tumblegrasp::synthesizer (Eigen only).

#include "tumblegrasp/synthesizer/bspline.hpp"
#include "tumblegrasp/synthesizer/entry.hpp"
#include "tumblegrasp/synthesizer/result.hpp"
#include "tumblegrasp/synthesizer/rigidization.hpp"
#include "tumblegrasp/synthesizer/sampled_reference.hpp"
#include "tumblegrasp/synthesizer/table.hpp"
