#include "trainer/ddpg/replay_buffer.h"

#include <cmath>
#include <string>

namespace aeropilot::ddpg {

ReplayBuffer::ReplayBuffer(int64_t capacity, int obs_size, int critic_obs_size, int action_size)
    : capacity_(capacity) {
  obs_.resize(obs_size, capacity);
  critic_obs_.resize(critic_obs_size, capacity);
  action_.resize(action_size, capacity);
  reward_.resize(1, capacity);
  discount_.resize(1, capacity);
  next_obs_.resize(obs_size, capacity);
  next_critic_obs_.resize(critic_obs_size, capacity);
  done_.resize(1, capacity);
}

void ReplayBuffer::Add(const float* obs, const float* critic_obs, const float* action, float reward,
                       float discount, const float* next_obs, const float* next_critic_obs, bool done) {
  const int64_t i = next_;
  obs_.col(i) = Eigen::Map<const nn::VectorF>(obs, obs_.rows());
  critic_obs_.col(i) = Eigen::Map<const nn::VectorF>(critic_obs, critic_obs_.rows());
  action_.col(i) = Eigen::Map<const nn::VectorF>(action, action_.rows());
  reward_(0, i) = reward;
  discount_(0, i) = discount;
  next_obs_.col(i) = Eigen::Map<const nn::VectorF>(next_obs, next_obs_.rows());
  next_critic_obs_.col(i) = Eigen::Map<const nn::VectorF>(next_critic_obs, next_critic_obs_.rows());
  done_(0, i) = done ? 1.0f : 0.0f;
  if (priorities_) priorities_->Added(i);
  next_ = (next_ + 1) % capacity_;
  if (size_ < capacity_) ++size_;
}

void ReplayBuffer::Resize(int n, Batch* b) const {
  b->obs.resize(obs_.rows(), n);
  b->critic_obs.resize(critic_obs_.rows(), n);
  b->action.resize(action_.rows(), n);
  b->reward.resize(1, n);
  b->discount.resize(1, n);
  b->next_obs.resize(next_obs_.rows(), n);
  b->next_critic_obs.resize(next_critic_obs_.rows(), n);
  b->done.resize(1, n);
}

void ReplayBuffer::Gather(int j, int64_t i, Batch* b) const {
  b->obs.col(j) = obs_.col(i);
  b->critic_obs.col(j) = critic_obs_.col(i);
  b->action.col(j) = action_.col(i);
  b->reward(0, j) = reward_(0, i);
  b->discount(0, j) = discount_(0, i);
  b->next_obs.col(j) = next_obs_.col(i);
  b->next_critic_obs.col(j) = next_critic_obs_.col(i);
  b->done(0, j) = done_(0, i);
}

void ReplayBuffer::Sample(int n, std::mt19937_64& rng, Batch* b) const {
  Resize(n, b);
  b->weight.resize(0, 0);
  b->slot.clear();
  std::uniform_int_distribution<int64_t> pick(0, size_ - 1);
  for (int j = 0; j < n; ++j) Gather(j, pick(rng), b);
}

void ReplayBuffer::EnablePriorities(const PriorityOptions& options) {
  priorities_.emplace(capacity_, options);
}

void ReplayBuffer::SamplePrioritised(int n, double beta, std::mt19937_64& rng, Batch* b) const {
  Resize(n, b);
  priorities_->Sample(n, size_, beta, rng, &b->slot, &b->weight);
  for (int j = 0; j < n; ++j) Gather(j, b->slot[j], b);
}

void ReplayBuffer::UpdatePriorities(const Batch& b, const MatrixF& td_error) {
  priorities_->Update(b.slot, td_error);
}

namespace {
// Columns [start, start + n) of the ring in insertion order, as a (n x rows) row-major tensor.
void AddOrdered(nn::TensorArchive* archive, const std::string& name, const MatrixF& m, int64_t size,
                int64_t oldest) {
  MatrixF ordered(m.rows(), size);
  for (int64_t k = 0; k < size; ++k) ordered.col(k) = m.col((oldest + k) % m.cols());
  // Column-major (rows x size) is the same bytes as row-major (size x rows).
  archive->AddF32(name, {size, m.rows()}, ordered.data());
}

absl::Status ReadOrdered(const nn::TensorArchive& archive, const std::string& name, MatrixF* m,
                         int64_t size) {
  const absl::StatusOr<std::vector<float>> data = archive.F32(name, {size, m->rows()});
  if (!data.ok()) return data.status();
  m->leftCols(size) = Eigen::Map<const MatrixF>(data->data(), m->rows(), size);
  return absl::OkStatus();
}
}  // namespace

void ReplayBuffer::AddTo(nn::TensorArchive* archive) const {
  const int64_t oldest = size_ < capacity_ ? 0 : next_;
  AddOrdered(archive, "replay/obs", obs_, size_, oldest);
  AddOrdered(archive, "replay/critic_obs", critic_obs_, size_, oldest);
  AddOrdered(archive, "replay/action", action_, size_, oldest);
  AddOrdered(archive, "replay/reward", reward_, size_, oldest);
  AddOrdered(archive, "replay/discount", discount_, size_, oldest);
  AddOrdered(archive, "replay/next_obs", next_obs_, size_, oldest);
  AddOrdered(archive, "replay/next_critic_obs", next_critic_obs_, size_, oldest);
  AddOrdered(archive, "replay/done", done_, size_, oldest);
  if (priorities_) {
    std::vector<double> p(size_);
    for (int64_t k = 0; k < size_; ++k) p[k] = priorities_->priority((oldest + k) % capacity_);
    archive->AddF64("replay/priority", {size_}, p.data());
    const double max_priority = priorities_->max_priority();
    archive->AddF64("replay/max_priority", {1}, &max_priority);
  }
}

absl::Status ReplayBuffer::ReadFrom(const nn::TensorArchive& archive) {
  const absl::StatusOr<std::vector<int64_t>> shape = archive.Shape("replay/reward");
  if (!shape.ok()) return shape.status();
  const int64_t n = shape->empty() ? -1 : (*shape)[0];
  if (n < 0 || n > capacity_)
    return absl::InvalidArgumentError("checkpoint: replay holds " + std::to_string(n) +
                                      " transitions, more than the capacity " +
                                      std::to_string(capacity_));
  for (auto [name, m] : {std::pair{"replay/obs", &obs_},
                         {"replay/critic_obs", &critic_obs_},
                         {"replay/action", &action_},
                         {"replay/reward", &reward_},
                         {"replay/discount", &discount_},
                         {"replay/next_obs", &next_obs_},
                         {"replay/next_critic_obs", &next_critic_obs_},
                         {"replay/done", &done_}})
    if (absl::Status s = ReadOrdered(archive, name, m, n); !s.ok()) return s;
  if (priorities_) {
    // A state saved without priorities cannot continue a prioritised run as it was.
    if (!archive.Shape("replay/priority").ok())
      return absl::InvalidArgumentError(
          "checkpoint: replay/priority: missing, the state was saved without prioritised replay "
          "(agent.prioritised_replay)");
    const absl::StatusOr<std::vector<double>> p = archive.F64("replay/priority", {n});
    if (!p.ok()) return p.status();
    const absl::StatusOr<std::vector<double>> max_p = archive.F64("replay/max_priority", {1});
    if (!max_p.ok()) return max_p.status();
    for (double v : *p)
      if (!(v > 0.0 && std::isfinite(v)))
        return absl::InvalidArgumentError("checkpoint: replay/priority: a priority is not finite and > 0");
    priorities_->Restore(*p, (*max_p)[0]);
  }
  size_ = n;
  next_ = n % capacity_;
  return absl::OkStatus();
}

}  // namespace aeropilot::ddpg
