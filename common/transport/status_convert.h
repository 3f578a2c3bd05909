// lodge::Status <-> lodge.v1.Error. ErrorCode values equal StatusCode values one to one
// (proto/lodge/v1/common.proto), so a worker's error reaches the client with its code intact.
// An ErrorCode outside the known range (a newer peer) becomes UNKNOWN with the number kept in
// the message.
#ifndef LODGE_COMMON_TRANSPORT_STATUS_CONVERT_H_
#define LODGE_COMMON_TRANSPORT_STATUS_CONVERT_H_

#include "common/base/status.h"
#include "lodge/v1/common.pb.h"

namespace lodge::transport {

void StatusToProto(const Status& status, v1::Error* out);
v1::Error StatusToProto(const Status& status);
Status StatusFromProto(const v1::Error& error);

}  // namespace lodge::transport

#endif  // LODGE_COMMON_TRANSPORT_STATUS_CONVERT_H_
