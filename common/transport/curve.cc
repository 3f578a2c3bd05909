#include "common/transport/curve.h"

#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>
#include <zmq.h>

#include <sstream>
#include <vector>
#include <zmq_addon.hpp>

#include "common/base/file_util.h"
#include "common/base/logging.h"
#include "common/transport/protocol.h"

namespace lodge::transport {
namespace {

constexpr size_t kZ85KeyChars = 40;
constexpr char kZapEndpoint[] = "inproc://zeromq.zap.01";  // fixed by the ZAP RFC (27/ZAP)
constexpr int kZapPollMs = 100;                            // stop-flag check interval

bool LooksLikeZ85Key(const std::string& s) {
  if (s.size() != kZ85KeyChars) return false;
  uint8_t raw[32];
  return zmq_z85_decode(raw, s.c_str()) != nullptr;
}

std::string Trim(std::string s) {
  const auto b = s.find_first_not_of(" \t\r");
  const auto e = s.find_last_not_of(" \t\r");
  return b == std::string::npos ? std::string() : s.substr(b, e - b + 1);
}

}  // namespace

StatusOr<CurveKeyPair> GenerateCurveKeyPair() {
  char pub[41], sec[41];
  if (zmq_curve_keypair(pub, sec) != 0) {
    return UnimplementedError(std::string("CURVE key generation failed (libzmq built without "
                                          "CURVE?): ") +
                              zmq_strerror(zmq_errno()));
  }
  return CurveKeyPair{pub, sec};
}

namespace {

// Writes `text` to `path` with `mode` from the first byte (a mkostemp temp file is 0600 and is
// fchmod-ed to `mode` before anything is written), fsyncs, and moves it into place: rename
// when overwriting, link() otherwise, which fails with EEXIST instead of replacing a file.
Status WriteKeyFile(const std::string& path, const std::string& text, mode_t mode, bool overwrite) {
  std::string tmp = path + ".tmp.XXXXXX";
  UniqueFd fd(::mkostemp(tmp.data(), O_CLOEXEC));
  if (fd.get() < 0) return ErrnoToStatus(errno, "cannot create " + path);
  auto fail = [&](int err, const std::string& what) {
    ::unlink(tmp.c_str());
    return ErrnoToStatus(err, what + path);
  };
  if (::fchmod(fd.get(), mode) != 0) return fail(errno, "cannot chmod ");
  if (::write(fd.get(), text.data(), text.size()) != static_cast<ssize_t>(text.size())) {
    return fail(errno, "cannot write ");
  }
  if (::fsync(fd.get()) != 0 || ::close(fd.Release()) != 0) return fail(errno, "cannot write ");
  if (overwrite) {
    if (::rename(tmp.c_str(), path.c_str()) != 0) return fail(errno, "cannot rename into ");
    return OkStatus();
  }
  if (::link(tmp.c_str(), path.c_str()) != 0) {
    const int err = errno;
    ::unlink(tmp.c_str());
    if (err == EEXIST)
      return AlreadyExistsError(path + " exists; not overwritten (--force replaces it)");
    return ErrnoToStatus(err, "cannot create " + path);
  }
  ::unlink(tmp.c_str());
  return OkStatus();
}

}  // namespace

Status WriteCurveKeyFiles(const std::string& prefix, const CurveKeyPair& keys, bool overwrite) {
  const std::string key_path = prefix + ".key", pub_path = prefix + ".pub";
  if (!overwrite) {
    for (const std::string& p : {key_path, pub_path}) {
      struct stat st {};
      if (::lstat(p.c_str(), &st) == 0) {
        return AlreadyExistsError(p + " exists; not overwritten (--force replaces it)");
      }
    }
  }
  LODGE_RETURN_IF_ERROR(WriteKeyFile(
      key_path, "public-key = " + keys.public_key + "\nsecret-key = " + keys.secret_key + "\n",
      0600, overwrite));
  return WriteKeyFile(pub_path, "public-key = " + keys.public_key + "\n", 0644, overwrite);
}

StatusOr<CurveKeyPair> ReadCurveKeyFile(const std::string& path, bool public_only) {
  LODGE_ASSIGN_OR_RETURN(std::string text, ReadFileString(path));
  CurveKeyPair keys;
  std::istringstream in(text);
  std::string line;
  while (std::getline(in, line)) {
    const auto eq = line.find('=');
    if (eq == std::string::npos) continue;
    const std::string name = Trim(line.substr(0, eq)), value = Trim(line.substr(eq + 1));
    if (name == "public-key") keys.public_key = value;
    if (name == "secret-key") keys.secret_key = value;
  }
  if (!LooksLikeZ85Key(keys.public_key)) {
    return InvalidArgumentError("key file " + path + " has no valid 'public-key = <40 Z85 chars>'");
  }
  if (!public_only && !LooksLikeZ85Key(keys.secret_key)) {
    return InvalidArgumentError("key file " + path +
                                " has no valid 'secret-key = <40 Z85 chars>' (a .pub file?)");
  }
  return keys;
}

StatusOr<std::set<std::string>> ReadCurveAllowList(const std::string& path) {
  LODGE_ASSIGN_OR_RETURN(std::string text, ReadFileString(path));
  std::set<std::string> keys;
  std::istringstream in(text);
  std::string line;
  int lineno = 0;
  while (std::getline(in, line)) {
    ++lineno;
    line = Trim(line);
    if (line.empty() || line[0] == '#') continue;  // ('#' is also a Z85 digit: whole lines only)
    const auto eq = line.find('=');
    if (eq != std::string::npos) {
      if (Trim(line.substr(0, eq)) == "secret-key") {
        return InvalidArgumentError("allow-list " + path + ":" + std::to_string(lineno) +
                                    " holds a secret key; list public keys only");
      }
      line = Trim(line.substr(eq + 1));
    }
    if (!LooksLikeZ85Key(line)) {
      return InvalidArgumentError("allow-list " + path + ":" + std::to_string(lineno) +
                                  " is not a 40-character Z85 public key");
    }
    keys.insert(line);
  }
  return keys;
}

Status ConfigureCurveServer(zmq::socket_t& socket, const CurveKeyPair& server_keys,
                            std::string_view zap_domain) {
  try {
    socket.set(zmq::sockopt::curve_server, 1);
    socket.set(zmq::sockopt::curve_secretkey, server_keys.secret_key);
    socket.set(zmq::sockopt::zap_domain, std::string(zap_domain));
  } catch (const zmq::error_t& e) {
    return InvalidArgumentError(std::string("CURVE server set-up failed: ") + e.what());
  }
  return OkStatus();
}

Status ConfigureCurveClient(zmq::socket_t& socket, const std::string& server_public_key,
                            const CurveKeyPair& client_keys) {
  try {
    socket.set(zmq::sockopt::curve_serverkey, server_public_key);
    socket.set(zmq::sockopt::curve_publickey, client_keys.public_key);
    socket.set(zmq::sockopt::curve_secretkey, client_keys.secret_key);
  } catch (const zmq::error_t& e) {
    return InvalidArgumentError(std::string("CURVE client set-up failed: ") + e.what());
  }
  return OkStatus();
}

ZapHandler::ZapHandler(zmq::context_t& context, std::set<std::string> allowed_workers,
                       std::set<std::string> allowed_clients)
    : context_(context),
      allowed_workers_(std::move(allowed_workers)),
      allowed_clients_(std::move(allowed_clients)) {}

ZapHandler::~ZapHandler() {
  stop_ = true;
  if (thread_.joinable()) thread_.join();
}

Status ZapHandler::Start() {
  try {
    zmq::socket_t socket(context_, zmq::socket_type::rep);
    socket.set(zmq::sockopt::linger, 0);
    socket.bind(kZapEndpoint);
    thread_ = std::thread([this, s = std::move(socket)]() mutable { Run(std::move(s)); });
  } catch (const zmq::error_t& e) {
    return InternalError(std::string("ZAP handler bind ") + kZapEndpoint + ": " + e.what());
  }
  return OkStatus();
}

void ZapHandler::Run(zmq::socket_t socket) {
  auto log = GetLogger("transport");
  while (!stop_) {
    zmq::pollitem_t item{socket.handle(), 0, ZMQ_POLLIN, 0};
    try {
      if (zmq::poll(&item, 1, std::chrono::milliseconds(kZapPollMs)) == 0) continue;
      std::vector<zmq::message_t> req;
      if (!zmq::recv_multipart(socket, std::back_inserter(req))) continue;
      // ZAP request: version, request id, domain, address, identity, mechanism, credentials...
      std::string version = req.size() > 0 ? req[0].to_string() : "";
      std::string request_id = req.size() > 1 ? req[1].to_string() : "";
      const std::string domain = req.size() > 2 ? req[2].to_string() : "";
      const std::string address = req.size() > 3 ? req[3].to_string() : "";
      const std::string mechanism = req.size() > 5 ? req[5].to_string() : "";
      std::string status_code = "400", status_text = "rejected", user_id;
      if (version == "1.0" && mechanism == "CURVE" && req.size() >= 7 && req[6].size() == 32) {
        char z85[41];
        zmq_z85_encode(z85, static_cast<const uint8_t*>(req[6].data()), 32);
        const std::string key(z85);
        const std::set<std::string>* allowed = domain == kZapDomainWorkers   ? &allowed_workers_
                                               : domain == kZapDomainClients ? &allowed_clients_
                                                                             : nullptr;
        if (allowed != nullptr && allowed->count(key) != 0) {
          status_code = "200";
          status_text = "OK";
          user_id = key;
        } else {
          ++rejected_;
          log->warn("rejected CURVE key {} from {} on domain '{}': not in the allow-list", key,
                    address, domain);
        }
      } else {
        ++rejected_;
        log->warn("rejected {} connection from {} on domain '{}': CURVE required", mechanism,
                  address, domain);
      }
      std::vector<zmq::const_buffer> reply = {zmq::buffer(version),     zmq::buffer(request_id),
                                              zmq::buffer(status_code), zmq::buffer(status_text),
                                              zmq::buffer(user_id),     zmq::const_buffer()};
      zmq::send_multipart(socket, reply);
    } catch (const zmq::error_t& e) {
      if (e.num() == ETERM) return;
      log->error("ZAP handler: {}", e.what());
    }
  }
}

}  // namespace lodge::transport
