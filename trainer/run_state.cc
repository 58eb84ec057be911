#include "trainer/run_state.h"

#include <sstream>

namespace aeropilot::trainer {

void RunProgress::AddReturn(double ret, int size) {
  window.push_back(ret);
  window_sum += ret;
  if (static_cast<int>(window.size()) > size) {
    window_sum -= window.front();
    window.pop_front();
  }
}

std::optional<double> RunProgress::average() const {
  if (window.empty()) return std::nullopt;
  return window_sum / window.size();
}

absl::Status SaveRunState(const std::string& path, const nn::Policy& policy, const ddpg::Agent& agent,
                          const ddpg::ReplayBuffer* replay, const std::mt19937_64& replay_rng,
                          const RunProgress& p, const std::string& config_yaml) {
  nn::TensorArchive archive;
  archive.metadata()["kind"] = kStateKind;
  policy.AddTo(&archive);
  agent.AddTo(&archive);
  if (replay) replay->AddTo(&archive);
  if (p.best_episode >= 0) archive.AddParameters("best_actor/", p.best_actor);
  std::ostringstream rng;
  rng << replay_rng;
  archive.metadata()["state"] = {
      {"completed", p.completed},       {"next_index", p.next_index},
      {"env_steps", p.env_steps},       {"updates_done", p.updates_done},
      {"diverged", p.diverged},         {"abandoned", p.abandoned},
      {"best_return", p.best_return},   {"best_episode", p.best_episode},
      {"window", std::vector<double>(p.window.begin(), p.window.end())},
      {"wall_s", p.wall_s},             {"replay_rng", rng.str()},
      {"replay_saved", replay != nullptr}, {"config", config_yaml},
      {"best_info", p.best_info}};
  return archive.Save(path);
}

namespace {

absl::Status InState(const std::string& path, const std::string& what) {
  return absl::InvalidArgumentError(path + ": metadata.state." + what);
}

}  // namespace

absl::Status LoadRunState(const std::string& path, ddpg::Agent* agent, ddpg::ReplayBuffer* replay,
                          std::mt19937_64* replay_rng, RunProgress* progress) {
  absl::StatusOr<nn::TensorArchive> loaded = nn::TensorArchive::Load(path);
  if (!loaded.ok()) return loaded.status();
  const nn::TensorArchive& archive = *loaded;
  if (archive.metadata().value("kind", nlohmann::json()) != kStateKind)
    return absl::InvalidArgumentError(path + ": not a trainer state (metadata.kind)");
  const nlohmann::json st = archive.metadata().value("state", nlohmann::json());
  if (!st.is_object()) return InState(path, "missing");
  RunProgress p;
  for (auto [name, field] : {std::pair{"completed", &p.completed}, {"next_index", &p.next_index},
                             {"env_steps", &p.env_steps}, {"updates_done", &p.updates_done},
                             {"diverged", &p.diverged}, {"abandoned", &p.abandoned},
                             {"best_episode", &p.best_episode}}) {
    if (!st.contains(name) || !st[name].is_number_integer()) return InState(path, std::string(name) + ": missing or not an integer");
    *field = st[name].get<int64_t>();
  }
  // -inf is written as null.
  if (st.contains("best_return") && st["best_return"].is_number()) p.best_return = st["best_return"].get<double>();
  if (!st.contains("window") || !st["window"].is_array()) return InState(path, "window: missing");
  for (const auto& r : st["window"]) {
    if (!r.is_number()) return InState(path, "window: not numbers");
    p.window.push_back(r.get<double>());
    p.window_sum += r.get<double>();
  }
  if (!st.contains("wall_s") || !st["wall_s"].is_number()) return InState(path, "wall_s: missing");
  p.wall_s = st["wall_s"].get<double>();
  if (!st.contains("replay_rng") || !st["replay_rng"].is_string()) return InState(path, "replay_rng: missing");
  std::istringstream rs(st["replay_rng"].get<std::string>());
  std::mt19937_64 rng;
  if (!(rs >> rng)) return InState(path, "replay_rng: not a generator state");

  if (absl::Status s = agent->ReadFrom(archive); !s.ok()) return absl::Status(s.code(), path + ": " + std::string(s.message()));
  if (st.value("replay_saved", false)) {
    if (absl::Status s = replay->ReadFrom(archive); !s.ok())
      return absl::Status(s.code(), path + ": " + std::string(s.message()));
  }
  if (p.best_episode >= 0 && archive.Has("best_actor/w0")) {
    p.best_actor = agent->actor().params();
    if (absl::Status s = archive.ReadParameters("best_actor/", &p.best_actor); !s.ok())
      return absl::Status(s.code(), path + ": " + std::string(s.message()));
    p.best_info = st.value("best_info", nlohmann::json::object());
  }
  *replay_rng = rng;
  *progress = std::move(p);
  return absl::OkStatus();
}

}  // namespace aeropilot::trainer
