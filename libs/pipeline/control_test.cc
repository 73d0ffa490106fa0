#include "pipeline/control.h"

#include <catch2/catch.hpp>

namespace stagecap {
namespace {

// The daemon's validation (ParseControlCommand) behind a fake service.
nlohmann::json Echo(const nlohmann::json& req) {
  const ControlCommand c = ParseControlCommand(req);
  if (c.verb == ControlCommand::Verb::kStatus) return {{"ok", true}, {"status", {{"frames", 3}}}};
  return {{"ok", true}, {"dir", c.dir}};
}

TEST_CASE("control requests: malformed ones get an error reply naming the problem", "[control]") {
  bool error = false;
  auto reply =
      nlohmann::json::parse(ControlServer::HandleText("{\"command\":\"status\"}", Echo, &error));
  CHECK_FALSE(error);
  CHECK(reply["ok"] == true);
  CHECK(reply["status"]["frames"] == 3);
  const std::vector<std::pair<std::string, std::string>> bad = {
      {"not json at all", "not JSON"},
      {"[1, 2]", "JSON object"},
      {"{\"cmd\": \"status\"}", "\"command\""},
      {"{\"command\": 5}", "\"command\""},
      {"{\"command\": \"fly\"}", "unknown command 'fly'"},
      {"{\"command\": \"start_recording\"}", "needs \"dir\""},
      {"{\"command\": \"start_recording\", \"dir\": \"\"}", "needs \"dir\""},
      {"{\"command\": \"start_recording\", \"dir\": 7}", "needs \"dir\""},
      {"", "not JSON"}};
  reply = nlohmann::json::parse(ControlServer::HandleText(
      R"({"command": "start_recording", "dir": "/tmp/take_1", "extra": 1})", Echo, &error));
  CHECK_FALSE(error);
  CHECK(reply["dir"] == "/tmp/take_1");
  for (const auto& [text, why] : bad) {
    INFO(text);
    reply = nlohmann::json::parse(ControlServer::HandleText(text, Echo, &error));
    CHECK(error);
    CHECK(reply["ok"] == false);
    CHECK_THAT(reply["error"].get<std::string>(), Catch::Contains(why));
  }
}

TEST_CASE("control socket: replies to garbage and keeps serving, loopback only", "[control]") {
  ControlOptions o;
  o.endpoint = "tcp://127.0.0.1:*";
  ControlServer server(o, Echo);
  const std::string e = server.bound_endpoint();
  CHECK(ControlRequest(e, nlohmann::json("\xff\xfe garbage"))["ok"] == false);
  CHECK(ControlRequest(e, {{"command", "status"}})["status"]["frames"] == 3);
  CHECK(server.requests() == 2);
  CHECK(server.errors() == 1);
  ControlOptions remote;
  remote.endpoint = "tcp://0.0.0.0:5599";
  CHECK_THROWS_WITH(ControlServer(remote, Echo), Catch::Contains("loopback"));
}

}  // namespace
}  // namespace stagecap
