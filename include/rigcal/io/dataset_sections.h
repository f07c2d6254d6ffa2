// Readers of problem.yaml's sections that other files share (the EuRoC layout's rigcal.yaml holds the same
// calibration_marks and protocol sections; problems/README.md).
#pragma once

#include <vector>

#include "rigcal/core/yaml_reader.h"
#include "rigcal/io/dataset.h"

namespace rigcal {

// A calibration_marks section: sigma (optional, m, >= 0; default d->marks_sigma) and marks (names unique,
// point_in_target and measured_in_base 3 numbers each), appended to d->marks.
void ReadCalibrationMarks(const YamlMap& section, Dataset* d);

// The protocol list of `parent` (absent: empty): kind, axis, start, duration (>= 0), frequency (>= 0), amplitude.
std::vector<ProtocolSegment> ReadProtocol(const YamlMap& parent);

}  // namespace rigcal
