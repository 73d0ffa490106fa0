// Fuzz harness: stagecapd's control requests (pipeline/control.h), as the
// control socket handles them: ControlServer::HandleText with the daemon's
// validation (ParseControlCommand). The reply must always be a JSON object
// with "ok" (the server never dies of a request).
#include <cstdio>
#include <cstdlib>

#include "fuzz_support.h"
#include "pipeline/control.h"

using namespace stagecap;

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const auto handler = [](const nlohmann::json& request) {
    const ControlCommand c = ParseControlCommand(request);
    return nlohmann::json{{"ok", true}, {"dir", c.dir}};
  };
  bool error = false;
  const std::string reply =
      ControlServer::HandleText(std::string(fuzz::AsText(data, size)), handler, &error);
  const nlohmann::json parsed = nlohmann::json::parse(reply, nullptr, false);
  if (!parsed.is_object() || !parsed.contains("ok") || parsed["ok"].get<bool>() == error) {
    std::fprintf(stderr, "control: malformed reply %s\n", reply.c_str());
    std::abort();
  }
  return 0;
}
