// LogCapture: collects what the named lodge loggers print while it lives, so a test can assert
// that a rejection was logged with its reason. Create it before the threads that log start and
// destroy it after they stopped (spdlog sink lists are not guarded).
#ifndef LODGE_TESTS_CLUSTER_LOG_CAPTURE_H_
#define LODGE_TESTS_CLUSTER_LOG_CAPTURE_H_

#include <spdlog/sinks/ostream_sink.h>

#include <algorithm>
#include <initializer_list>
#include <memory>
#include <sstream>
#include <string>
#include <vector>

#include "common/base/logging.h"

namespace lodge::testing {

class LogCapture {
 public:
  LogCapture(std::initializer_list<const char*> loggers = {"coordinator", "transport", "worker"})
      : sink_(std::make_shared<spdlog::sinks::ostream_sink_mt>(out_)) {
    for (const char* name : loggers) {
      auto logger = GetLogger(name);
      logger->sinks().push_back(sink_);
      loggers_.push_back(logger);
    }
  }
  ~LogCapture() {
    for (auto& l : loggers_) {
      auto& sinks = l->sinks();
      sinks.erase(std::remove(sinks.begin(), sinks.end(), sink_), sinks.end());
    }
  }
  std::string text() {
    sink_->flush();
    return out_.str();
  }
  bool Contains(const std::string& s) { return text().find(s) != std::string::npos; }

 private:
  std::ostringstream out_;
  std::shared_ptr<spdlog::sinks::ostream_sink_mt> sink_;
  std::vector<std::shared_ptr<spdlog::logger>> loggers_;
};

}  // namespace lodge::testing

#endif  // LODGE_TESTS_CLUSTER_LOG_CAPTURE_H_
