#include "tasks/image_cost_model.hpp"

#include <tbb/parallel_for.h>

#include <algorithm>
#include <map>
#include <mutex>
#include <stdexcept>

#include "tasks/task_kinds.hpp"

namespace cinesched {
namespace {

int wire_bytes_per_pixel(ImageType type) { return 4 * (1 + payload_planes(type)); }

// What a collective's cost depends on besides the run: the ranks, its
// images, their owners and a gather's root (a C(i) and a one-image MC cost
// the same). Plans of different policies number their tasks alike, so a
// cache keyed on the TaskId alone would give one plan's multi-image
// composite the cost of another plan's C(i).
struct CollectiveShape {
  int ranks = 0;
  std::vector<int> images, owners;
  int root = -1;
};

CollectiveShape shape_of(const Plan& plan, TaskId id) {
  const Task& t = plan.task(id);
  CollectiveShape s{.ranks = plan.ranks()};
  if (t.kind == kinds::composite) {
    s.images = {int(t.args.at(0))};
    s.owners = {int(t.args.at(1))};
  } else if (t.kind == kinds::multi_composite) {
    for (std::int64_t i : t.args) s.images.push_back(int(i));
    for (DataId out : t.outputs) s.owners.push_back(plan.data()[out].rank);
  } else if (t.kind == kinds::gather) {
    if (t.outputs.empty()) return s;
    for (std::int64_t i : t.args) s.images.push_back(int(i));
    for (DataId in : t.inputs) s.owners.push_back(plan.data()[in].rank);
    s.root = plan.data()[t.outputs.front()].rank;
  } else {
    throw std::invalid_argument("'" + t.name + "' is not a collective the model knows");
  }
  if (s.owners.size() != s.images.size()) {
    throw std::invalid_argument("'" + t.name + "': images and owners do not pair up");
  }
  return s;
}

// Images whose sub-images are alike on every rank (active pixels and
// written spans) cost alike: a collective is known by their class, not by
// which image it is. An estimate's images are all of one class.
std::string key_of(const CollectiveShape& s, std::span<const int> image_class) {
  const int head[2] = {s.ranks, s.root};
  std::string key(reinterpret_cast<const char*>(head), sizeof head);
  for (int i : s.images) {
    key.append(reinterpret_cast<const char*>(&image_class[i]), sizeof(int));
  }
  key.append(reinterpret_cast<const char*>(s.owners.data()), s.owners.size() * sizeof(int));
  return key;
}

// Per image, the first image of the run alike with it on every rank.
std::vector<int> image_classes(const MeasuredRun& run) {
  const int n = run.job.images;
  const std::vector<double>* columns[] = {&run.active_pixels, &run.written_pixels,
                                          &run.written_first};
  auto column = [&](int i) {
    std::vector<double> c;
    for (const std::vector<double>* v : columns) {
      if (v->empty()) continue;
      for (int p = 0; p < run.ranks; ++p) c.push_back(v->at(std::size_t(p) * n + i));
    }
    return c;
  };
  std::vector<int> of(static_cast<std::size_t>(n));
  std::map<std::vector<double>, int> first;
  for (int i = 0; i < n; ++i) of[i] = first.try_emplace(column(i), i).first->second;
  return of;
}

CompositeWork work_of(const MeasuredRun& run, const NetworkModel& network,
                      const CollectiveShape& shape) {
  const auto& [P, images, owners, root] = shape;
  const int n = run.job.images;
  if (images.empty()) return {};
  // A per-rank, per-image array of the run cut to this collective's images
  // (empty stays empty: the run did not record it).
  auto of_images = [&](const std::vector<double>& per_image) {
    std::vector<double> out(per_image.empty() ? 0 : std::size_t(P) * images.size());
    for (std::size_t e = 0; e < out.size(); ++e) {
      out[e] = per_image.at(e / images.size() * n + images[e % images.size()]);
    }
    return out;
  };
  const std::vector<double> active = of_images(run.active_pixels);
  const std::vector<double> written = of_images(run.written_pixels);
  const std::vector<double> first = of_images(run.written_first);
  const std::vector<double> drawn = of_images(run.drawn_pixels);
  CompositeBatch batch{.ranks = P,
                       .images = int(images.size()),
                       .pixels = std::size_t(run.job.width) * run.job.height,
                       .bytes_per_pixel = wire_bytes_per_pixel(run.job.type),
                       .active = active,
                       .owners = owners,
                       .written = written,
                       .written_first = first,
                       .drawn = drawn};
  std::vector<CompositeWork> work = root >= 0
                                        ? gather_work(batch, root, run.job.compositor.transport)
                                        : composite_work(batch, run.job.compositor);
  return busiest_work(work, network);
}

}  // namespace

ImageCostModel::ImageCostModel(const MeasuredRun& run, NetworkModel network)
    : run_(run), network_(std::move(network)), image_class_(image_classes(run)) {}

CompositeWork ImageCostModel::collective_work(const Plan& plan, TaskId id) const {
  return work_of(run_, network_, shape_of(plan, id));
}

void ImageCostModel::precompute(const std::vector<const Plan*>& plans) const {
  std::vector<std::pair<std::string, CollectiveShape>> distinct;
  std::unordered_map<std::string, std::size_t> seen;
  std::shared_lock known(mutex_);
  for (const Plan* plan : plans) {
    for (TaskId id : plan->collectives()) {
      CollectiveShape shape = shape_of(*plan, id);
      std::string key = key_of(shape, image_class_);
      if (collective_seconds_.contains(key) || seen.contains(key)) continue;
      seen.emplace(key, distinct.size());
      distinct.emplace_back(std::move(key), std::move(shape));
    }
  }
  // The largest batches first, so that no worker starts one last.
  std::stable_sort(distinct.begin(), distinct.end(), [](const auto& a, const auto& b) {
    return a.second.images.size() > b.second.images.size();
  });
  known.unlock();
  std::vector<double> seconds(distinct.size());
  tbb::parallel_for(std::size_t(0), distinct.size(), [&](std::size_t k) {
    seconds[k] = work_seconds(work_of(run_, network_, distinct[k].second), network_);
  });
  std::unique_lock lock(mutex_);
  for (std::size_t k = 0; k < distinct.size(); ++k) {
    collective_seconds_.emplace(std::move(distinct[k].first), seconds[k]);
  }
}

double ImageCostModel::seconds(const Plan& plan, TaskId id, int rank) const {
  const Task& t = plan.task(id);
  if (t.kind == kinds::render) return run_.r(rank, int(t.args.at(0)));
  if (t.kind == kinds::write) return double(t.args.size()) * run_.write_seconds_per_image;
  const CollectiveShape shape = shape_of(plan, id);
  std::string key = key_of(shape, image_class_);
  {
    std::shared_lock lock(mutex_);
    if (auto it = collective_seconds_.find(key); it != collective_seconds_.end()) return it->second;
  }
  const double seconds = work_seconds(work_of(run_, network_, shape), network_);
  std::unique_lock lock(mutex_);
  return collective_seconds_.try_emplace(std::move(key), seconds).first->second;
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
      sum.pixels += w.pixels;
    }
    work.push_back(sum);
    seconds.push_back(run.composite_busy_seconds);
  }
  if (fitted) *fitted = int(work.size());
  return fit_network(work, seconds, std::move(base));
}

}  // namespace cinesched
