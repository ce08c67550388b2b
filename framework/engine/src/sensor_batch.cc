#include "pmon/framework/sensor_batch.h"

namespace pmon {
namespace {

using Column = google::protobuf::RepeatedField<double>;

struct ConstColumns {
  const Column* wrench[kWrenchAxes];
  const Column* motion[kMotionAxes];
};
struct Columns {
  Column* wrench[kWrenchAxes];
  Column* motion[kMotionAxes];
};

ConstColumns Of(const pmon::v1::SensorBatch& b) {
  return {{&b.fx(), &b.fy(), &b.fz(), &b.tx(), &b.ty(), &b.tz()},
          {&b.x(), &b.y(), &b.theta(), &b.vx(), &b.vy(), &b.wz()}};
}
Columns Of(pmon::v1::SensorBatch* b) {
  return {{b->mutable_fx(), b->mutable_fy(), b->mutable_fz(), b->mutable_tx(), b->mutable_ty(),
           b->mutable_tz()},
          {b->mutable_x(), b->mutable_y(), b->mutable_theta(), b->mutable_vx(), b->mutable_vy(),
           b->mutable_wz()}};
}

}  // namespace

void ToSamples(const pmon::v1::SensorBatch& b, std::vector<Sample>* out) {
  const int n = b.stamp_ns_size();
  out->resize(n);
  const ConstColumns c = Of(b);
  for (int i = 0; i < n; ++i) {
    Sample& s = (*out)[i];
    s.stamp_ns = b.stamp_ns(i);
    for (int a = 0; a < kWrenchAxes; ++a) {
      s.wrench[a] = c.wrench[a]->size() == n ? c.wrench[a]->Get(i) : kNaN;
    }
    for (int a = 0; a < kMotionAxes; ++a) {
      s.motion[a] = c.motion[a]->size() == n ? c.motion[a]->Get(i) : kNaN;
    }
  }
}

std::vector<Sample> ToSamples(const pmon::v1::SensorBatch& b) {
  std::vector<Sample> out;
  ToSamples(b, &out);
  return out;
}

void AppendSample(const Sample& s, bool with_motion, pmon::v1::SensorBatch* b) {
  const Columns c = Of(b);
  b->add_stamp_ns(s.stamp_ns);
  for (int a = 0; a < kWrenchAxes; ++a) c.wrench[a]->Add(s.wrench[a]);
  if (with_motion) {
    for (int a = 0; a < kMotionAxes; ++a) c.motion[a]->Add(s.motion[a]);
  }
}

void AppendSamples(std::span<const Sample> samples, pmon::v1::SensorBatch* b) {
  bool motion = false;
  for (const Sample& s : samples) motion = motion || s.has_motion();
  for (const Sample& s : samples) AppendSample(s, motion, b);
}

void ClearSamples(pmon::v1::SensorBatch* b) {
  b->clear_stamp_ns();
  const Columns c = Of(b);
  for (Column* col : c.wrench) col->Clear();
  for (Column* col : c.motion) col->Clear();
}

}  // namespace pmon
