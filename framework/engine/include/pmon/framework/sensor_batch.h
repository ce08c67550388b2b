#pragma once
// The one conversion between the wire's columnar pmon.v1.SensorBatch (signal.proto: stamp_ns and
// one repeated double per axis) and pmon::Sample rows (signal.h). Used by dataset I/O, the
// Scorbot driver's sensor stream and the monitor server.
//
// Columns ⇄ axes, in Sample's order: fx fy fz tx ty tz → Sample::wrench[0..5]; x y theta vx vy wz
// → Sample::motion[0..5]. A column that is absent (fewer values than stamps) becomes NaN on every
// sample — a missing axis is NaN, never zero (signal.h). Writing, the motion columns are written
// for every sample when any sample of the call has motion, else left out. Nothing is validated
// here: ValidateBatch (dataset.h) checks a batch from the outside first.
//
// Allocation: ToSamples(batch, out) reuses `out`'s capacity (a stream that keeps its vector
// allocates only for a batch larger than any before); AppendSample grows the columns (protobuf
// keeps their capacity across ClearSamples).
//
//   std::vector<Sample> rows;
//   ToSamples(batch, &rows);            // columns → rows
//   v1::SensorBatch b;
//   AppendSamples(rows, &b);            // rows → columns

#include <span>
#include <vector>

#include "pmon/framework/signal.h"
#include "pmon/v1/signal.pb.h"

namespace pmon {

// Columns → rows, into `out` (resized to the batch's stamp count).
void ToSamples(const pmon::v1::SensorBatch& batch, std::vector<Sample>* out);
std::vector<Sample> ToSamples(const pmon::v1::SensorBatch& batch);

// Rows → columns, appended to `batch`.
void AppendSamples(std::span<const Sample> samples, pmon::v1::SensorBatch* batch);
// One row; `with_motion` writes the six motion columns too (keep it the same for a whole batch).
void AppendSample(const Sample& sample, bool with_motion, pmon::v1::SensorBatch* batch);
// Empties stamp_ns and every axis column, keeping their capacity (and frame_id).
void ClearSamples(pmon::v1::SensorBatch* batch);

}  // namespace pmon
