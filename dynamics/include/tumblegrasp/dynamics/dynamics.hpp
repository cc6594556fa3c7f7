#pragma once
/// \file
/// Umbrella header of the dynamics component.
#include "tumblegrasp/dynamics/algorithms.hpp"
#include "tumblegrasp/dynamics/data.hpp"
#include "tumblegrasp/dynamics/model.hpp"
#include "tumblegrasp/dynamics/payload.hpp"
#include "tumblegrasp/dynamics/spatial.hpp"
#include "tumblegrasp/dynamics/target.hpp"
#include "tumblegrasp/dynamics/urdf.hpp"
