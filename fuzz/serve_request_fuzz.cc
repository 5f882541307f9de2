// libFuzzer target for the policy server's requests (serve::DecodeRequest: msgpack with bounded
// containers, then the schema of serve/protocol.h). Contract: any bytes either decode or throw
// serve::RequestError (never another exception, a crash or a leak); PeekRequestId never
// throws; a decoded request encodes back to bytes that decode to the same request.
#include <cstdint>
#include <cstdlib>

#include "serve/protocol.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  using namespace muvla::serve;
  Limits limits;
  limits.max_request_bytes = 1 << 20;
  limits.max_image_side = 64;
  (void)PeekRequestId(data, size, limits);
  Request r;
  try {
    r = DecodeRequest(data, size, limits);
  } catch (const RequestError&) {
    return 0;
  }
  const std::string again = EncodeRequest(r);
  const Request back = DecodeRequest(again.data(), again.size(), limits);
  if (back.op != r.op || back.id != r.id || back.session != r.session || back.is_first != r.is_first ||
      back.obs.cameras != r.obs.cameras || back.obs.proprio != r.obs.proprio ||
      back.obs.instruction != r.obs.instruction || back.obs.step != r.obs.step ||
      back.obs.phase != r.obs.phase)
    std::abort();
  return 0;
}
