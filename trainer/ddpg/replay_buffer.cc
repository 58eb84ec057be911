#include "trainer/ddpg/replay_buffer.h"

#include <stdexcept>
#include <string>

namespace aeropilot::ddpg {

ReplayBuffer::ReplayBuffer(int64_t capacity, int obs_size, int critic_obs_size, int action_size)
    : capacity_(capacity) {
  if (capacity <= 0) throw std::invalid_argument("agent.replay_capacity: must be > 0");
  obs_.resize(obs_size, capacity);
  critic_obs_.resize(critic_obs_size, capacity);
  action_.resize(action_size, capacity);
  reward_.resize(1, capacity);
  next_obs_.resize(obs_size, capacity);
  next_critic_obs_.resize(critic_obs_size, capacity);
  done_.resize(1, capacity);
}

void ReplayBuffer::Add(const float* obs, const float* critic_obs, const float* action, float reward,
                       const float* next_obs, const float* next_critic_obs, bool done) {
  const int64_t i = next_;
  obs_.col(i) = Eigen::Map<const nn::VectorF>(obs, obs_.rows());
  critic_obs_.col(i) = Eigen::Map<const nn::VectorF>(critic_obs, critic_obs_.rows());
  action_.col(i) = Eigen::Map<const nn::VectorF>(action, action_.rows());
  reward_(0, i) = reward;
  next_obs_.col(i) = Eigen::Map<const nn::VectorF>(next_obs, next_obs_.rows());
  next_critic_obs_.col(i) = Eigen::Map<const nn::VectorF>(next_critic_obs, next_critic_obs_.rows());
  done_(0, i) = done ? 1.0f : 0.0f;
  next_ = (next_ + 1) % capacity_;
  if (size_ < capacity_) ++size_;
}

void ReplayBuffer::Sample(int n, std::mt19937_64& rng, Batch* b) const {
  if (size_ == 0) throw std::logic_error("replay: sample from an empty buffer");
  b->obs.resize(obs_.rows(), n);
  b->critic_obs.resize(critic_obs_.rows(), n);
  b->action.resize(action_.rows(), n);
  b->reward.resize(1, n);
  b->next_obs.resize(next_obs_.rows(), n);
  b->next_critic_obs.resize(next_critic_obs_.rows(), n);
  b->done.resize(1, n);
  std::uniform_int_distribution<int64_t> pick(0, size_ - 1);
  for (int j = 0; j < n; ++j) {
    const int64_t i = pick(rng);
    b->obs.col(j) = obs_.col(i);
    b->critic_obs.col(j) = critic_obs_.col(i);
    b->action.col(j) = action_.col(i);
    b->reward(0, j) = reward_(0, i);
    b->next_obs.col(j) = next_obs_.col(i);
    b->next_critic_obs.col(j) = next_critic_obs_.col(i);
    b->done(0, j) = done_(0, i);
  }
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

void ReadOrdered(const nn::TensorArchive& archive, const std::string& name, MatrixF* m,
                 int64_t size) {
  const std::vector<float> data = archive.F32(name, {size, m->rows()});
  m->leftCols(size) = Eigen::Map<const MatrixF>(data.data(), m->rows(), size);
}
}  // namespace

void ReplayBuffer::AddTo(nn::TensorArchive* archive) const {
  const int64_t oldest = size_ < capacity_ ? 0 : next_;
  AddOrdered(archive, "replay/obs", obs_, size_, oldest);
  AddOrdered(archive, "replay/critic_obs", critic_obs_, size_, oldest);
  AddOrdered(archive, "replay/action", action_, size_, oldest);
  AddOrdered(archive, "replay/reward", reward_, size_, oldest);
  AddOrdered(archive, "replay/next_obs", next_obs_, size_, oldest);
  AddOrdered(archive, "replay/next_critic_obs", next_critic_obs_, size_, oldest);
  AddOrdered(archive, "replay/done", done_, size_, oldest);
}

void ReplayBuffer::ReadFrom(const nn::TensorArchive& archive) {
  const int64_t n = archive.Shape("replay/reward")[0];
  if (n > capacity_)
    throw std::runtime_error("checkpoint: replay holds " + std::to_string(n) +
                             " transitions, more than the capacity " + std::to_string(capacity_));
  ReadOrdered(archive, "replay/obs", &obs_, n);
  ReadOrdered(archive, "replay/critic_obs", &critic_obs_, n);
  ReadOrdered(archive, "replay/action", &action_, n);
  ReadOrdered(archive, "replay/reward", &reward_, n);
  ReadOrdered(archive, "replay/next_obs", &next_obs_, n);
  ReadOrdered(archive, "replay/next_critic_obs", &next_critic_obs_, n);
  ReadOrdered(archive, "replay/done", &done_, n);
  size_ = n;
  next_ = n % capacity_;
}

}  // namespace aeropilot::ddpg
