// `lodge list` paging (ListRequest / ListReply, proto/lodge/v1/client.proto): a coordinator that
// has run for months holds more jobs than one reply may carry, so a list is answered a page at a
// time, oldest job first (Scheduler::ListPage's order), each page bounded by a job count and by
// the message limit. The page token is opaque to clients: "<created_unix>:<job id>" of the page's
// last job, the created_unix printed shortest-round-trip (std::to_chars), so the next page starts
// strictly after that key even if the job was deleted in between.
#ifndef LODGE_COORDINATOR_LIST_PAGE_H_
#define LODGE_COORDINATOR_LIST_PAGE_H_

#include <cstddef>
#include <cstdint>
#include <functional>
#include <optional>
#include <string>

#include "common/base/status.h"
#include "coordinator/scheduler.h"
#include "lodge/v1/client.pb.h"

namespace lodge::coordinator {

// Jobs per page when a request names none, and the most one may ask for.
inline constexpr uint32_t kDefaultListPageSize = 1000;
inline constexpr uint32_t kMaxListPageSize = 10000;
// Bytes of a reply kept free for its envelope, request id and token: a page stops before its
// jobs pass max_message_bytes minus this (a JobInfo is a few hundred bytes).
inline constexpr size_t kListReplyHeadroomBytes = 4096;
// A page token longer than this is not one a coordinator gave (ids are short).
inline constexpr size_t kMaxListTokenBytes = 256;

std::string EncodeListToken(const Scheduler::ListKey& key);
// nullopt for ""; INVALID_ARGUMENT naming the token for anything a coordinator did not give.
StatusOr<std::optional<Scheduler::ListKey>> DecodeListToken(const std::string& token);

// Fills `reply` with the page `request` asks for; `decorate` adds the server's fields to each job
// before it is measured. INVALID_ARGUMENT for a bad token.
Status FillListPage(const Scheduler& scheduler, int total_capacity, const v1::ListRequest& request,
                    size_t max_message_bytes, const std::function<void(v1::JobInfo*)>& decorate,
                    v1::ListReply* reply);

}  // namespace lodge::coordinator

#endif  // LODGE_COORDINATOR_LIST_PAGE_H_
