#include "trainer/env_fleet.h"

#include <algorithm>
#include <bit>
#include <cstring>
#include <string>

#include <spdlog/spdlog.h>

namespace aeropilot::trainer {
namespace {

static_assert(std::endian::native == std::endian::little,
              "the columnar arrays are little-endian and copied as they are");

constexpr int kStateColumns = 13;  // ResultColumns.states: State's fields 1..13

template <class T>
std::string Packed(const std::vector<T>& values) {
  return std::string(reinterpret_cast<const char*>(values.data()), values.size() * sizeof(T));
}

template <class T>
T At(const std::string& bytes, size_t index) {
  T v;
  std::memcpy(&v, bytes.data() + index * sizeof(T), sizeof(T));
  return v;
}

// OK if `c` holds `rows` rows of every array this fleet reads (states always:
// it asks for them; seeds and options at reset); Internal otherwise, so a
// malformed reply is never read past its end.
absl::Status CheckColumns(const v1::ResultColumns& c, size_t rows, bool reset) {
  const size_t obs = c.observation_dim();
  const bool ok = c.rows() == rows && c.episode_ids().size() == rows * 8 &&
                  c.observations().size() == rows * obs * 8 && c.rewards().size() == rows * 8 &&
                  c.terminated().size() == rows && c.truncated().size() == rows &&
                  c.state_dim() == kStateColumns && c.states().size() == rows * kStateColumns * 8 &&
                  (!reset || (c.seeds().size() == rows * 8 && c.options_size() == static_cast<int>(rows)));
  if (ok) return absl::OkStatus();
  return absl::InternalError("env server answered a batch of " + std::to_string(rows) +
                             " episodes with malformed columns (" + std::to_string(c.rows()) + " rows)");
}

// Row `i` of `c` (checked by CheckColumns) as the item form's EpisodeResult.
void FillRow(const v1::ResultColumns& c, int i, bool reset, v1::EpisodeResult* out) {
  out->set_episode_id(At<uint64_t>(c.episode_ids(), i));
  const int obs = static_cast<int>(c.observation_dim());
  auto* o = out->mutable_observation();
  o->Resize(obs, 0.0);
  std::memcpy(o->mutable_data(), c.observations().data() + static_cast<size_t>(i) * obs * 8, obs * 8);
  out->set_reward(At<double>(c.rewards(), i));
  out->set_terminated(c.terminated()[i] != 0);
  out->set_truncated(c.truncated()[i] != 0);
  const auto state = [&](int k) { return At<double>(c.states(), static_cast<size_t>(i) * kStateColumns + k); };
  v1::State* s = out->mutable_state();
  s->set_t(state(0));
  s->set_alpha(state(1));
  s->set_q(state(2));
  s->set_theta(state(3));
  s->set_mach(state(4));
  s->set_h(state(5));
  s->set_delta(state(6));
  s->set_delta_dot(state(7));
  s->set_az(state(8));
  s->set_az_ref(state(9));
  s->set_x_i(state(10));
  s->set_az_cmd(state(11));
  s->set_step(static_cast<uint32_t>(state(12)));
  if (reset) {
    out->set_seed(At<uint64_t>(c.seeds(), i));
    *out->mutable_options() = c.options(i);
  } else {
    out->clear_seed();
    out->clear_options();
  }
}

}  // namespace

EnvFleet::EnvFleet(const FleetOptions& options) : options_(options) {
  for (const auto& target : options_.targets) {
    for (int k = 0; k < options_.workers_per_target; ++k) {
      Worker w;
      w.session = std::make_unique<EnvSession>(target, options_.security);
      w.slots.resize(options_.episodes_per_worker);
      workers_.push_back(std::move(w));
    }
  }
}

int EnvFleet::slot_count() const {
  return static_cast<int>(workers_.size()) * options_.episodes_per_worker;
}

absl::Status EnvFleet::Connect(std::chrono::milliseconds timeout) {
  if (workers_.empty()) return absl::InvalidArgumentError("--target: at least one env server is needed");
  int up = 0;
  for (auto& w : workers_) {
    if (Reconnect(w, timeout)) ++up;
    else spdlog::warn("{}", std::string(last_connect_error_.message()));
  }
  if (up == 0) {
    if (last_connect_error_.code() != absl::StatusCode::kUnavailable) return last_connect_error_;
    return absl::UnavailableError("no env server reachable (" + std::string(last_connect_error_.message()) + ")");
  }
  return absl::OkStatus();
}

bool EnvFleet::Reconnect(Worker& w, std::chrono::milliseconds timeout) {
  if (absl::Status s = w.session->Open(timeout); !s.ok()) {
    last_connect_error_ = s;
    BackOff(w);
    return false;
  }
  w.up = true;
  w.backoff_s = 0.5;
  DropSlots(w);
  return true;
}

void EnvFleet::ReconnectDue() {
  for (auto& w : workers_) {
    if (w.up || Clock::now() < w.retry_at) continue;
    if (Reconnect(w, std::chrono::milliseconds(250))) {
      ++reconnects_;
      spdlog::info("reconnected to {}", w.session->target());
    }
  }
}

bool EnvFleet::any_up() const {
  return std::any_of(workers_.begin(), workers_.end(), [](const Worker& w) { return w.up; });
}

EnvSession* EnvFleet::AnySession() {
  for (auto& w : workers_)
    if (w.up) return w.session.get();
  return nullptr;
}

void EnvFleet::Down(Worker& w, const absl::Status& why) {
  int running = 0;
  for (const auto& s : w.slots) running += s.live ? 1 : 0;
  spdlog::warn("lost {}: {}; its {} running episodes are dropped, retrying with backoff",
               w.session->target(), std::string(why.message()), running);
  DropSlots(w);
  w.session->Close();
  BackOff(w);
}

void EnvFleet::DropSlots(Worker& w) {
  for (auto& s : w.slots) {
    if (s.live) {
      --in_flight_;
      ++abandoned_;
    }
    s.live = false;
    s.episode_id = 0;
  }
}

void EnvFleet::BackOff(Worker& w) {
  w.up = false;
  w.retry_at = Clock::now() + std::chrono::milliseconds(static_cast<int>(w.backoff_s * 1000));
  w.backoff_s = std::min(2.0 * w.backoff_s, 10.0);
}

absl::Status EnvFleet::StartEpisodes(
    int64_t wanted, const std::function<v1::EpisodeOptions(int slot)>& options_for,
    const std::function<absl::Status(int slot, const v1::EpisodeResult&)>& started) {
  for (size_t wi = 0; wi < workers_.size(); ++wi) {
    Worker& w = workers_[wi];
    if (!w.up) continue;
    v1::SessionRequest request;
    v1::ResetColumns* columns = request.mutable_reset()->mutable_columns();
    std::vector<int> order;
    std::vector<uint64_t> ids;
    for (int k = 0; k < options_.episodes_per_worker; ++k) {
      Slot& s = w.slots[k];
      if (s.live || in_flight_ + static_cast<int64_t>(order.size()) >= wanted) continue;
      const int slot = static_cast<int>(wi) * options_.episodes_per_worker + k;
      ids.push_back(s.episode_id);
      *columns->add_per_episode_options() = options_for(slot);
      order.push_back(k);
    }
    if (order.empty()) continue;
    columns->set_episode_ids(Packed(ids));
    columns->set_with_state(true);
    v1::SessionResponse response;
    if (absl::Status s = w.session->Call(&request, &response); !s.ok()) {
      if (w.session->is_open())  // an in-band error: our request is wrong
        return absl::FailedPreconditionError("env server rejected a reset: " + std::string(s.message()));
      Down(w, s);
      continue;
    }
    const v1::ResultColumns& results = response.reset().columns();
    if (absl::Status s = CheckColumns(results, order.size(), /*reset=*/true); !s.ok()) return s;
    for (size_t i = 0; i < order.size(); ++i) {
      Slot& s = w.slots[order[i]];
      FillRow(results, static_cast<int>(i), /*reset=*/true, &row_);
      s.episode_id = row_.episode_id();
      s.live = true;
      ++in_flight_;
      if (absl::Status st = started(static_cast<int>(wi) * options_.episodes_per_worker + order[i], row_); !st.ok())
        return st;
    }
  }
  return absl::OkStatus();
}

std::vector<int> EnvFleet::LiveSlots() const {
  std::vector<int> live;
  for (size_t wi = 0; wi < workers_.size(); ++wi) {
    if (!workers_[wi].up) continue;
    for (int k = 0; k < options_.episodes_per_worker; ++k)
      if (workers_[wi].slots[k].live) live.push_back(static_cast<int>(wi) * options_.episodes_per_worker + k);
  }
  return live;
}

void EnvFleet::SendSteps(
    const std::function<void(int slot, google::protobuf::RepeatedField<double>*)>& action_of) {
  for (size_t wi = 0; wi < workers_.size(); ++wi) {
    Worker& w = workers_[wi];
    w.sent = false;
    if (!w.up) continue;
    w.sent_ids.clear();
    w.actions.clear();
    size_t action_dim = 0;
    for (int k = 0; k < options_.episodes_per_worker; ++k) {
      if (!w.slots[k].live) continue;
      w.sent_ids.push_back(w.slots[k].episode_id);
      action_.Clear();
      action_of(static_cast<int>(wi) * options_.episodes_per_worker + k, &action_);
      if (w.sent_ids.size() == 1) action_dim = static_cast<size_t>(action_.size());
      // Rows of another size make actions the wrong shape: the server names it.
      w.actions.insert(w.actions.end(), action_.begin(), action_.end());
    }
    if (w.sent_ids.empty()) continue;
    v1::StepColumns* columns = w.step_request.mutable_step()->mutable_columns();
    columns->mutable_episode_ids()->assign(reinterpret_cast<const char*>(w.sent_ids.data()),
                                           w.sent_ids.size() * sizeof(uint64_t));
    columns->set_action_dim(static_cast<uint32_t>(action_dim));
    columns->mutable_actions()->assign(reinterpret_cast<const char*>(w.actions.data()),
                                       w.actions.size() * sizeof(double));
    columns->set_with_state(true);
    if (absl::Status s = w.session->Send(&w.step_request); s.ok()) w.sent = true;
    else Down(w, s);
  }
}

absl::Status EnvFleet::ReceiveSteps(
    const std::function<absl::StatusOr<bool>(int slot, const v1::EpisodeResult&)>& result) {
  for (size_t wi = 0; wi < workers_.size(); ++wi) {
    Worker& w = workers_[wi];
    if (!w.sent) continue;
    w.sent = false;
    v1::SessionResponse& response = w.step_response;
    if (absl::Status s = w.session->Receive(&response); !s.ok()) {
      Down(w, s);
      continue;
    }
    if (response.has_error())
      return absl::FailedPreconditionError("env server rejected a step: " +
                                           std::to_string(response.error().code()) + ": " +
                                           response.error().message());
    const v1::ResultColumns& results = response.step().columns();
    if (absl::Status s = CheckColumns(results, w.sent_ids.size(), /*reset=*/false); !s.ok()) return s;
    int next = 0;
    for (int k = 0; k < options_.episodes_per_worker; ++k) {
      Slot& s = w.slots[k];
      if (!s.live) continue;
      if (static_cast<size_t>(next) >= w.sent_ids.size())
        return absl::InternalError("env server answered a step with too few results");
      FillRow(results, next, /*reset=*/false, &row_);
      if (row_.episode_id() != s.episode_id)
        return absl::InternalError("env server answered a step with episode " + std::to_string(row_.episode_id()) +
                                   " in row " + std::to_string(next) + ", expected " +
                                   std::to_string(s.episode_id));
      ++next;
      absl::StatusOr<bool> over = result(static_cast<int>(wi) * options_.episodes_per_worker + k, row_);
      if (!over.ok()) return over.status();
      if (*over) {
        s.live = false;
        --in_flight_;
      }
    }
  }
  return absl::OkStatus();
}

void EnvFleet::Close() {
  for (auto& w : workers_) w.session->Close();
}

}  // namespace aeropilot::trainer
