#include "coordinator/list_page.h"

#include <charconv>
#include <cmath>
#include <system_error>
#include <vector>

#include "common/transport/envelope.h"

namespace lodge::coordinator {

std::string EncodeListToken(const Scheduler::ListKey& key) {
  char buf[64];
  const auto res = std::to_chars(buf, buf + sizeof buf, key.created_unix);
  return std::string(buf, res.ptr) + ":" + key.id;
}

StatusOr<std::optional<Scheduler::ListKey>> DecodeListToken(const std::string& token) {
  if (token.empty()) return std::optional<Scheduler::ListKey>();
  const auto bad = [&] {
    return InvalidArgumentError("list page_token \"" + transport::Printable(token, 64) +
                                "\" was not given by this coordinator");
  };
  if (token.size() > kMaxListTokenBytes) return bad();
  const size_t colon = token.find(':');
  if (colon == std::string::npos || colon + 1 == token.size()) return bad();
  Scheduler::ListKey key;
  const char* end = token.data() + colon;
  const auto res = std::from_chars(token.data(), end, key.created_unix);
  if (res.ec != std::errc() || res.ptr != end || !std::isfinite(key.created_unix)) return bad();
  key.id = token.substr(colon + 1);
  return std::optional<Scheduler::ListKey>(std::move(key));
}

Status FillListPage(const Scheduler& scheduler, int total_capacity, const v1::ListRequest& request,
                    size_t max_message_bytes, const std::function<void(v1::JobInfo*)>& decorate,
                    v1::ListReply* reply) {
  LODGE_ASSIGN_OR_RETURN(std::optional<Scheduler::ListKey> after,
                         DecodeListToken(request.page_token()));
  const uint32_t size = request.page_size() == 0 ? kDefaultListPageSize
                                                 : std::min(request.page_size(), kMaxListPageSize);
  bool more = false;
  std::vector<v1::JobInfo> jobs = scheduler.ListPage(total_capacity, after, size, &more);
  const size_t budget =
      max_message_bytes > kListReplyHeadroomBytes ? max_message_bytes - kListReplyHeadroomBytes : 0;
  size_t bytes = 0;
  for (size_t i = 0; i < jobs.size(); ++i) {
    v1::JobInfo& info = jobs[i];
    decorate(&info);
    // A repeated message field costs its bytes plus a tag and a length of at most 1 + 5 bytes.
    const size_t cost = info.ByteSizeLong() + 6;
    if (i > 0 && bytes + cost > budget) {
      more = true;
      break;
    }
    bytes += cost;
    *reply->add_jobs() = std::move(info);
  }
  if (more && reply->jobs_size() > 0) {
    const v1::JobInfo& last = reply->jobs(reply->jobs_size() - 1);
    reply->set_next_page_token(EncodeListToken({last.created_unix(), last.job_id()}));
  }
  return OkStatus();
}

}  // namespace lodge::coordinator
