#include "server/env/batch_errors.h"

#include <algorithm>
#include <cstdio>
#include <cstring>

#include "server/protocol/packed_array.h"

namespace aeropilot::env {

absl::Status BatchTooLarge(const std::string& list, size_t n, uint32_t max_batch,
                           const char* noun) {
  return absl::ResourceExhaustedError(list + ": " + std::to_string(n) + " " + noun +
                                      " exceed the batch limit of " + std::to_string(max_batch));
}

absl::Status DecodeColumnIds(const std::string& bytes, uint32_t max_batch,
                             std::string_view empty_why, std::vector<EpisodeId>* ids) {
  constexpr std::string_view kField = "columns.episode_ids";
  size_t n = 0;
  if (absl::Status s = protocol::PackedU64Count(kField, bytes, &n); !s.ok()) return s;
  if (n == 0) {
    return absl::InvalidArgumentError(std::string(kField) + ": empty batch (" +
                                      std::string(empty_why) + ")");
  }
  if (n > max_batch) return BatchTooLarge(std::string(kField), n, max_batch, "rows");
  ids->resize(n);
  std::memcpy(ids->data(), bytes.data(), n * sizeof(EpisodeId));
  return absl::OkStatus();
}

absl::Status DuplicateInBatch(const std::string& dup_field, EpisodeId id,
                              const std::string& first_row) {
  return absl::InvalidArgumentError(dup_field + ": episode " + std::to_string(id) +
                                    " appears more than once in the batch (also " + first_row +
                                    "); each episode at most once per request");
}

absl::Status NotFound(const std::string& field, EpisodeId id, Lookup why, bool session_caller,
                      double idle_expiry_s) {
  std::string m = field + ": episode " + std::to_string(id) + " not found";
  switch (why) {
    case Lookup::kLive:
    case Lookup::kUnknown:
      m += " (unknown id, or closed, expired or ended with its stream long ago)";
      break;
    case Lookup::kClosed: m += ": it was closed"; break;
    case Lookup::kExpired: {
      char buf[64];
      std::snprintf(buf, sizeof buf, "%g", idle_expiry_s);
      m += ": it expired after ";
      m += buf;
      m += " s without a Reset or Step";
      break;
    }
    case Lookup::kSessionEnded: m += ": it ended with the Session stream that created it"; break;
    case Lookup::kOtherOwner:
      m += session_caller
               ? ": it is not owned by this Session stream (a stream uses only the episodes it "
                 "created)"
               : ": it belongs to a Session stream, and only that stream can use it";
      break;
  }
  return absl::NotFoundError(m);
}

std::pair<int, int> FindDuplicate(std::vector<std::pair<EpisodeId, int>>& ids) {
  std::sort(ids.begin(), ids.end());
  std::pair<int, int> dup{-1, -1};
  for (size_t k = 1; k < ids.size(); ++k) {
    if (ids[k].first == ids[k - 1].first && ids[k].first != 0) {
      // ids[k - 1] is the earliest of the run (pairs sort by index second).
      size_t first = k - 1;
      while (first > 0 && ids[first - 1].first == ids[k].first) --first;
      if (dup.first < 0 || ids[k].second < dup.first) dup = {ids[k].second, ids[first].second};
    }
  }
  return dup;
}

}  // namespace aeropilot::env
