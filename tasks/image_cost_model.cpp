#include "tasks/image_cost_model.hpp"

#include <algorithm>
#include <stdexcept>

#include "tasks/task_kinds.hpp"

namespace cinesched {
namespace {

int wire_bytes_per_pixel(ImageType type) { return 4 * (1 + payload_planes(type)); }

}  // namespace

ImageCostModel::ImageCostModel(const MeasuredRun& run, NetworkModel network)
    : run_(run), network_(std::move(network)) {}

CompositeWork ImageCostModel::collective_work(const Plan& plan, TaskId id) const {
  const Task& t = plan.task(id);
  const int P = plan.ranks();
  const int n = run_.job.images;
  std::vector<int> images, owners;
  int root = -1;
  if (t.kind == kinds::composite) {
    images = {int(t.args.at(0))};
    owners = {int(t.args.at(1))};
  } else if (t.kind == kinds::multi_composite) {
    for (std::int64_t i : t.args) images.push_back(int(i));
    for (DataId out : t.outputs) owners.push_back(plan.data()[out].rank);
  } else if (t.kind == kinds::gather) {
    if (t.outputs.empty()) return {};
    for (std::int64_t i : t.args) images.push_back(int(i));
    for (DataId in : t.inputs) owners.push_back(plan.data()[in].rank);
    root = plan.data()[t.outputs.front()].rank;
  } else {
    throw std::invalid_argument("'" + t.name + "' is not a collective the model knows");
  }
  if (owners.size() != images.size()) {
    throw std::invalid_argument("'" + t.name + "': images and owners do not pair up");
  }
  std::vector<double> active(std::size_t(P) * images.size());
  for (int p = 0; p < P; ++p) {
    for (std::size_t k = 0; k < images.size(); ++k) {
      active[std::size_t(p) * images.size() + k] =
          run_.active_pixels.at(std::size_t(p) * n + images[k]);
    }
  }
  CompositeBatch batch{.ranks = P,
                       .images = int(images.size()),
                       .pixels = std::size_t(run_.job.width) * run_.job.height,
                       .bytes_per_pixel = wire_bytes_per_pixel(run_.job.type),
                       .active = active,
                       .owners = owners};
  std::vector<CompositeWork> work =
      root >= 0 ? gather_work(batch, root) : composite_work(batch, run_.job.compositor);
  return *std::max_element(work.begin(), work.end(), [&](const auto& a, const auto& b) {
    return work_seconds(a, network_) < work_seconds(b, network_);
  });
}

double ImageCostModel::seconds(const Plan& plan, TaskId id, int rank) const {
  const Task& t = plan.task(id);
  if (t.kind == kinds::render) return run_.r(rank, int(t.args.at(0)));
  if (t.kind == kinds::write) return double(t.args.size()) * run_.write_seconds_per_image;
  auto [it, inserted] = collective_seconds_.try_emplace(id, 0.0);
  if (inserted) it->second = work_seconds(collective_work(plan, id), network_);
  return it->second;
}

NetworkModel calibrate(const MeasuredRun& run, const Plan& recorded, NetworkModel base,
                       int* fitted) {
  const ImageCostModel model(run, base);
  std::vector<CompositeWork> work;
  std::vector<double> seconds;
  if (!run.collectives.empty()) {
    std::unordered_map<std::string, double> measured;
    for (const MeasuredCollective& c : run.collectives) measured[c.name] = c.work_seconds;
    for (TaskId id : recorded.collectives()) {
      auto it = measured.find(recorded.task(id).name);
      if (it == measured.end()) continue;
      work.push_back(model.collective_work(recorded, id));
      seconds.push_back(it->second);
    }
  } else if (run.composite_busy_seconds > 0) {
    // One sample: every collective together against the least busy rank's
    // composite time, the one that waited least for the others.
    CompositeWork sum;
    for (TaskId id : recorded.collectives()) {
      CompositeWork w = model.collective_work(recorded, id);
      sum.rounds += w.rounds;
      sum.messages += w.messages;
      sum.bytes_out += w.bytes_out;
      sum.bytes_in += w.bytes_in;
    }
    work.push_back(sum);
    seconds.push_back(run.composite_busy_seconds);
  }
  if (fitted) *fitted = int(work.size());
  return fit_network(work, seconds, std::move(base));
}

}  // namespace cinesched
