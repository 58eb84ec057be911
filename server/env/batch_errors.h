// The batch-level errors of Reset / Step / Close, shared by both wire forms
// (per-episode items and columns): the form only changes the field paths
// (docs/bad-input.md, docs/protocol.md "Columnar batches"); and the one
// decoding of the columnar id array, whose checks raise them.
#pragma once

#include <cstdint>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

#include "absl/status/status.h"
#include "server/env/episode_registry.h"

namespace aeropilot::env {

// RESOURCE_EXHAUSTED "<list>: 9 items exceed the batch limit of 8".
absl::Status BatchTooLarge(const std::string& list, size_t n, uint32_t max_batch,
                           const char* noun = "items");

// Decodes the columnar id array `bytes` (columns.episode_ids of StepColumns
// and ResetColumns) into `ids`: INVALID_ARGUMENT if it is not whole uint64
// values, or is empty ("columns.episode_ids: empty batch (<empty_why>)"),
// RESOURCE_EXHAUSTED past `max_batch` rows (BatchTooLarge).
absl::Status DecodeColumnIds(const std::string& bytes, uint32_t max_batch,
                             std::string_view empty_why, std::vector<EpisodeId>* ids);

// INVALID_ARGUMENT "<dup_field>: episode <id> appears more than once in the
// batch (also <first_row>); each episode at most once per request".
absl::Status DuplicateInBatch(const std::string& dup_field, EpisodeId id,
                              const std::string& first_row);

// NOT_FOUND "<field>: episode <id> not found<why>" for an id that is not a
// live episode usable by `session_caller`'s kind of caller.
absl::Status NotFound(const std::string& field, EpisodeId id, Lookup why, bool session_caller,
                      double idle_expiry_s);

// The index of the first row (in request order) whose id repeats an earlier
// one, and that earlier row; {-1, -1} if all ids differ. Ignores id 0.
// `ids` holds (id, row) pairs and is sorted in place.
std::pair<int, int> FindDuplicate(std::vector<std::pair<EpisodeId, int>>& ids);

}  // namespace aeropilot::env
