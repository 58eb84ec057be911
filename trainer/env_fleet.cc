#include "trainer/env_fleet.h"

#include <algorithm>

#include <spdlog/spdlog.h>

namespace aeropilot::trainer {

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
    std::vector<int> order;
    for (int k = 0; k < options_.episodes_per_worker; ++k) {
      Slot& s = w.slots[k];
      if (s.live || in_flight_ + static_cast<int64_t>(order.size()) >= wanted) continue;
      const int slot = static_cast<int>(wi) * options_.episodes_per_worker + k;
      auto* item = request.mutable_reset()->add_episodes();
      item->set_episode_id(s.episode_id);
      *item->mutable_options() = options_for(slot);
      order.push_back(k);
    }
    if (order.empty()) continue;
    v1::SessionResponse response;
    if (absl::Status s = w.session->Call(&request, &response); !s.ok()) {
      if (w.session->is_open())  // an in-band error: our request is wrong
        return absl::FailedPreconditionError("env server rejected a reset: " + std::string(s.message()));
      Down(w, s);
      continue;
    }
    if (response.reset().episodes_size() != static_cast<int>(order.size()))
      return absl::InternalError("env server answered a reset of " + std::to_string(order.size()) +
                                 " episodes with " + std::to_string(response.reset().episodes_size()));
    for (size_t i = 0; i < order.size(); ++i) {
      Slot& s = w.slots[order[i]];
      const v1::EpisodeResult& r = response.reset().episodes(static_cast<int>(i));
      s.episode_id = r.episode_id();
      s.live = true;
      ++in_flight_;
      if (absl::Status st = started(static_cast<int>(wi) * options_.episodes_per_worker + order[i], r); !st.ok())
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
    v1::SessionRequest request;
    auto* step = request.mutable_step();
    for (int k = 0; k < options_.episodes_per_worker; ++k) {
      if (!w.slots[k].live) continue;
      auto* item = step->add_steps();
      item->set_episode_id(w.slots[k].episode_id);
      action_of(static_cast<int>(wi) * options_.episodes_per_worker + k, item->mutable_action());
    }
    if (step->steps_size() == 0) continue;
    if (absl::Status s = w.session->Send(&request); s.ok()) w.sent = true;
    else Down(w, s);
  }
}

absl::Status EnvFleet::ReceiveSteps(
    const std::function<absl::StatusOr<bool>(int slot, const v1::EpisodeResult&)>& result) {
  for (size_t wi = 0; wi < workers_.size(); ++wi) {
    Worker& w = workers_[wi];
    if (!w.sent) continue;
    w.sent = false;
    v1::SessionResponse response;
    if (absl::Status s = w.session->Receive(&response); !s.ok()) {
      Down(w, s);
      continue;
    }
    if (response.has_error())
      return absl::FailedPreconditionError("env server rejected a step: " +
                                           std::to_string(response.error().code()) + ": " +
                                           response.error().message());
    int next = 0;
    for (int k = 0; k < options_.episodes_per_worker; ++k) {
      Slot& s = w.slots[k];
      if (!s.live) continue;
      if (next >= response.step().results_size())
        return absl::InternalError("env server answered a step with too few results");
      absl::StatusOr<bool> over =
          result(static_cast<int>(wi) * options_.episodes_per_worker + k, response.step().results(next++));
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
