// SPDX-License-Identifier: Apache-2.0
// plumbd's live page and bumped-camera watch, end to end in a private network namespace: a
// solver-role plumbd on a simulated 8-camera room serves its page on an ephemeral port; headless
// Chromium loads it (one camera-<id> element per camera, numbers that change between two loads,
// a screenshot); bad HTTP input gets 4xx and the daemon lives on; after the solve the report is
// served; one camera turned by 0.2 degrees after the calibration is flagged, the others are
// not, and the republished pose agrees with the truth within its reported uncertainty. With a
// key file the page has start/stop/solve buttons: Chromium, driven over the DevTools protocol,
// presses them with a wrong key (refused, the page says why) and with the right one (collecting).
#include <arpa/inet.h>
#include <gtest/gtest.h>
#include <sys/wait.h>

#include <Eigen/Geometry>
#include <nlohmann/json.hpp>
#include <random>
#include <regex>

#include "daemon/lcm_messages.h"
#include "solver/math/constants.h"
#include "solver/math/statistics.h"
#include "tests/daemon_test_support.h"

namespace plumb {
namespace {

using daemon_test::Child;
using daemon_test::FreshDir;
using daemon_test::MakeSimulatedRoom;
using daemon_test::Peer;
using std::chrono::milliseconds;
using std::chrono::seconds;

// Sends `request` to 127.0.0.1:`port` as raw bytes; the whole response (until the server
// closes or 5 s pass), "" when the connection failed. (The sending side is not shut after the
// request: the server would take that for a dead peer and might answer nothing.)
std::string RawHttp(int port, const std::string& request) {
  const int s = ::socket(AF_INET, SOCK_STREAM | SOCK_CLOEXEC, 0);
  if (s < 0) return "";
  sockaddr_in addr{};
  addr.sin_family = AF_INET;
  addr.sin_port = htons(static_cast<uint16_t>(port));
  addr.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
  if (::connect(s, reinterpret_cast<sockaddr*>(&addr), sizeof(addr)) != 0) {
    ::close(s);
    return "";
  }
  // In pieces, reading between them: a server that refuses a request early answers before it
  // has read all of it, and what it has not read would reset the connection under its answer.
  size_t sent = 0;
  bool answered = false;
  while (sent < request.size() && !answered) {
    const size_t piece = std::min<size_t>(16384, request.size() - sent);
    const ssize_t n = ::send(s, request.data() + sent, piece, MSG_NOSIGNAL);
    if (n <= 0) break;
    sent += static_cast<size_t>(n);
    pollfd p{s, POLLIN, 0};
    answered = ::poll(&p, 1, 1) > 0;
  }
  std::string response;
  char buf[65536];
  const auto end = std::chrono::steady_clock::now() + seconds(5);
  while (std::chrono::steady_clock::now() < end) {
    pollfd p{s, POLLIN, 0};
    if (::poll(&p, 1, 200) <= 0) continue;
    const ssize_t n = ::recv(s, buf, sizeof(buf), 0);
    if (n <= 0) break;
    response.append(buf, static_cast<size_t>(n));
    // A complete answer (headers and Content-Length bytes of body): done, whether or not the
    // server keeps the connection open.
    const size_t head = response.find("\r\n\r\n");
    std::smatch m;
    const std::string headers = response.substr(0, head);
    if (head != std::string::npos &&
        std::regex_search(headers, m, std::regex("Content-Length: (\\d+)", std::regex::icase)) &&
        response.size() >= head + 4 + std::stoul(m[1])) {
      break;
    }
  }
  ::close(s);
  return response;
}

// The status code of an HTTP response, 0 when there is none.
int StatusCode(const std::string& response) {
  std::smatch m;
  if (std::regex_search(response, m, std::regex("^HTTP/1\\.[01] (\\d{3})"))) {
    return std::stoi(m[1]);
  }
  return 0;
}

std::string Body(const std::string& response) {
  const size_t at = response.find("\r\n\r\n");
  return at == std::string::npos ? "" : response.substr(at + 4);
}

std::string Get(int port, const std::string& path) {
  return RawHttp(port, "GET " + path + " HTTP/1.1\r\nHost: 127.0.0.1\r\nConnection: close\r\n\r\n");
}

// Headless Chromium driven over --remote-debugging-pipe: the DevTools protocol as NUL-separated
// JSON messages, read by Chromium on its fd 3 and written on its fd 4.
class ChromiumPipe {
 public:
  ChromiumPipe() = default;
  ChromiumPipe(const ChromiumPipe&) = delete;
  ChromiumPipe& operator=(const ChromiumPipe&) = delete;
  ~ChromiumPipe() {
    if (pid_ > 0) {
      ::kill(pid_, SIGKILL);
      ::waitpid(pid_, nullptr, 0);
    }
    if (to_ >= 0) ::close(to_);
    if (from_ >= 0) ::close(from_);
  }

  // Starts Chromium (its output in `log`) and opens a tab on `url`; false when it failed.
  bool Open(const std::string& user_data_dir, const std::string& log, const std::string& url) {
    std::vector<std::string> args = {"/usr/bin/chromium",
                                     "--headless",
                                     "--no-sandbox",
                                     "--disable-gpu",
                                     "--user-data-dir=" + user_data_dir,
                                     "--remote-debugging-pipe",
                                     "about:blank"};
    std::vector<char*> argv;
    argv.reserve(args.size() + 1);
    for (std::string& a : args) argv.push_back(a.data());
    argv.push_back(nullptr);
    int in[2], out[2];
    if (::pipe2(in, O_CLOEXEC) != 0 || ::pipe2(out, O_CLOEXEC) != 0) return false;
    const int log_fd = ::open(log.c_str(), O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, 0644);
    pid_ = ::fork();
    if (pid_ == 0) {
      // Above 4 first, so that the dup2()s below cannot overwrite one another.
      const int r = ::fcntl(in[0], F_DUPFD, 10);
      const int w = ::fcntl(out[1], F_DUPFD, 10);
      ::dup2(r, 3);
      ::dup2(w, 4);
      if (log_fd >= 0) {
        ::dup2(log_fd, 1);
        ::dup2(log_fd, 2);
      }
      ::execv(argv[0], argv.data());
      ::_exit(127);
    }
    ::close(in[0]);
    ::close(out[1]);
    if (log_fd >= 0) ::close(log_fd);
    to_ = in[1];
    from_ = out[0];
    if (pid_ < 0) return false;
    const nlohmann::json target = Call("Target.createTarget", {{"url", url}});
    if (!target.contains("targetId")) return false;
    const nlohmann::json attached =
        Call("Target.attachToTarget", {{"targetId", target["targetId"]}, {"flatten", true}});
    if (!attached.contains("sessionId")) return false;
    session_ = attached["sessionId"];
    return true;
  }

  // The value of a JavaScript expression in the tab (awaited when it is a promise).
  nlohmann::json Evaluate(const std::string& expression) {
    const nlohmann::json r = Call(
        "Runtime.evaluate",
        {{"expression", expression}, {"returnByValue", true}, {"awaitPromise", true}}, session_);
    if (r.contains("exceptionDetails")) {
      ADD_FAILURE() << expression << ": " << r["exceptionDetails"].dump();
      return nullptr;
    }
    return r.contains("result") && r["result"].contains("value") ? r["result"]["value"]
                                                                 : nlohmann::json();
  }

  // Waits until `expression` is a non-empty string (or true); its last value.
  nlohmann::json WaitFor(const std::string& expression, std::chrono::milliseconds timeout) {
    const auto end = std::chrono::steady_clock::now() + timeout;
    nlohmann::json v;
    while (std::chrono::steady_clock::now() < end) {
      v = Evaluate(expression);
      if ((v.is_string() && !v.get<std::string>().empty()) || v == true) return v;
      std::this_thread::sleep_for(milliseconds(50));
    }
    return v;
  }

 private:
  // Sends one command and returns its result ({} on a failure or after 20 s).
  nlohmann::json Call(const std::string& method, const nlohmann::json& params,
                      const std::string& session = "") {
    nlohmann::json m = {{"id", next_id_}, {"method", method}, {"params", params}};
    if (!session.empty()) m["sessionId"] = session;
    const std::string text = m.dump() + '\0';
    if (::write(to_, text.data(), text.size()) != static_cast<ssize_t>(text.size())) return {};
    const int id = next_id_++;
    const auto end = std::chrono::steady_clock::now() + seconds(20);
    while (std::chrono::steady_clock::now() < end) {
      for (size_t at = buffer_.find('\0'); at != std::string::npos; at = buffer_.find('\0')) {
        const nlohmann::json reply = nlohmann::json::parse(buffer_.substr(0, at), nullptr, false);
        buffer_.erase(0, at + 1);
        if (reply.is_object() && reply.value("id", -1) == id) {
          if (reply.contains("error")) ADD_FAILURE() << method << ": " << reply["error"].dump();
          return reply.value("result", nlohmann::json::object());
        }
      }
      pollfd p{from_, POLLIN, 0};
      if (::poll(&p, 1, 200) <= 0) continue;
      char buf[65536];
      const ssize_t n = ::read(from_, buf, sizeof(buf));
      if (n <= 0) break;
      buffer_.append(buf, static_cast<size_t>(n));
    }
    ADD_FAILURE() << method << ": no answer from Chromium";
    return {};
  }

  pid_t pid_ = -1;
  int to_ = -1, from_ = -1;
  int next_id_ = 1;
  std::string buffer_, session_;
};

class DaemonLiveTest : public daemon_test::DaemonTest {
 protected:
  // Starts a solver-role plumbd for `rig` with the live page on an ephemeral port; returns the
  // port it logged (0 when it did not come up).
  int StartDaemon(Child* child, const Rig& rig, const std::string& extra) {
    if (!StartPlumbd(child,
                     daemon_test::SolverConfigYaml(rig, "live", "http: {port: 0}\n" + extra))) {
      return 0;
    }
    const std::regex bound("live page at http://127\\.0\\.0\\.1:(\\d+)/");
    const auto end = std::chrono::steady_clock::now() + seconds(20);
    while (std::chrono::steady_clock::now() < end && child->Running()) {
      std::smatch m;
      const std::string log = child->Log();
      if (std::regex_search(log, m, bound)) return std::stoi(m[1]);
      std::this_thread::sleep_for(milliseconds(50));
    }
    return 0;
  }

  // The status document, parsed (null when it could not be fetched).
  static nlohmann::json ApiStatus(int port) {
    const std::string r = Get(port, "/api/status");
    if (StatusCode(r) != 200) return nullptr;
    nlohmann::json j = nlohmann::json::parse(Body(r), nullptr, /*allow_exceptions=*/false);
    if (j.is_discarded()) {
      ADD_FAILURE() << "/api/status is not JSON (" << r.size() << " bytes): " << r.substr(0, 400)
                    << " ... " << r.substr(r.size() > 400 ? r.size() - 400 : 0);
      return nullptr;
    }
    return j;
  }

  // Waits until /api/status satisfies `done`.
  static bool WaitStatus(int port, const std::function<bool(const nlohmann::json&)>& done,
                         std::chrono::milliseconds timeout) {
    const auto end = std::chrono::steady_clock::now() + timeout;
    while (std::chrono::steady_clock::now() < end) {
      const nlohmann::json s = ApiStatus(port);
      if (!s.is_null() && !s.is_discarded() && done(s)) return true;
      std::this_thread::sleep_for(milliseconds(100));
    }
    return false;
  }

  // Runs headless Chromium with `args` + `url`; its output ("" and a failure when it failed).
  std::string Chromium(const std::vector<std::string>& args, const std::string& url) {
    std::vector<std::string> argv = {"/usr/bin/chromium", "--headless", "--no-sandbox",
                                     "--disable-gpu", "--user-data-dir=" + dir_ + "/chromium"};
    argv.insert(argv.end(), args.begin(), args.end());
    argv.push_back(url);
    std::string out;
    const int rc = daemon_test::RunCommand(argv, &out, seconds(60));
    EXPECT_EQ(rc, 0) << out.substr(out.size() > 2000 ? out.size() - 2000 : 0);
    return rc == 0 ? out : "";
  }
};

// The rendered DOM's value of `class_name` inside the element of camera `id`.
std::string CameraField(const std::string& dom, const std::string& id,
                        const std::string& class_name) {
  const size_t at = dom.find("id=\"camera-" + id + "\"");
  if (at == std::string::npos) return "";
  std::smatch m;
  const std::string rest = dom.substr(at, 4000);
  if (!std::regex_search(rest, m, std::regex("class=\"" + class_name + "\">([^<]*)<"))) return "";
  return m[1];
}

TEST_F(DaemonLiveTest, PageInHeadlessChromiumUpdatesAndTheReportIsServed) {
  if (::access("/usr/bin/chromium", X_OK) != 0) GTEST_SKIP() << "no /usr/bin/chromium";
  const auto room = MakeSimulatedRoom(120, 3, 0.3);
  Child plumbd;
  const int port = StartDaemon(
      &plumbd, room.dataset.rig,
      "collection: {instants_per_camera: 60, auto_solve: false, start_on_boot: true}\n");
  ASSERT_GT(port, 0) << plumbd.Log();
  Peer peer;
  ASSERT_TRUE(peer.good());
  const size_t n = room.messages.size();
  // A third of the collection, then the page; another third, the page again. (Published at
  // once: LCM may drop some of a burst, hence 90 %.)
  auto publish = [&](size_t from, size_t to) {
    for (size_t i = from; i < to; ++i) peer.Publish("PLUMB_OBSERVATIONS", room.messages[i]);
    return WaitStatus(
        port,
        [&](const nlohmann::json& s) {
          int64_t frames = 0;
          for (const auto& c : s["cameras"]) frames += c["frames"].get<int64_t>();
          // Received, or the collection stopped by itself (every camera has its instants).
          return frames >= static_cast<int64_t>(to) * 9 / 10 || s["state"] != "collecting";
        },
        seconds(10));
  };
  ASSERT_TRUE(publish(0, n / 3)) << plumbd.Log();
  const std::string url = "http://127.0.0.1:" + std::to_string(port) + "/";
  const auto t0 = std::chrono::steady_clock::now();
  const std::string dom1 = Chromium({"--dump-dom"}, url);
  const double first_load_s =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  ASSERT_TRUE(publish(n / 3, 2 * n / 3));
  const std::string dom2 = Chromium({"--dump-dom"}, url);
  std::printf("headless Chromium: page loaded and dumped in %.2f s\n", first_load_s);
  for (const CameraInfo& c : room.dataset.rig.cameras) {
    for (const std::string* dom : {&dom1, &dom2}) {
      EXPECT_EQ(std::count(dom->begin(), dom->end(), '\0'), 0);
      EXPECT_NE(dom->find("id=\"camera-" + c.id + "\""), std::string::npos) << c.id;
    }
    const std::string a = CameraField(dom1, c.id, "instants");
    const std::string b = CameraField(dom2, c.id, "instants");
    ASSERT_FALSE(a.empty()) << c.id << "\n" << dom1.substr(0, 3000);
    ASSERT_FALSE(b.empty()) << c.id;
    EXPECT_LT(std::stoll(a), std::stoll(b)) << c.id << ": the page did not follow the collection";
    EXPECT_EQ(CameraField(dom1, c.id, "phase"), "collecting") << c.id;  // < 60 instants.
    EXPECT_EQ(CameraField(dom2, c.id, "phase"), std::stoll(b) >= 60 ? "enough" : "collecting")
        << c.id;
    EXPECT_EQ(CameraField(dom2, c.id, "state"), "unknown") << c.id;  // No capture host reports.
  }
  // One camera element per camera.
  size_t elements = 0;
  for (size_t at = dom2.find("id=\"camera-"); at != std::string::npos;
       at = dom2.find("id=\"camera-", at + 1)) {
    ++elements;
  }
  EXPECT_EQ(elements, room.dataset.rig.cameras.size());
  EXPECT_NE(dom2.find("all cameras are linked"), std::string::npos);
  // No key file: read-only, no buttons.
  EXPECT_NE(dom2.find("id=\"commands\" hidden=\"\""), std::string::npos);

  // The rest, the solve; its verdict and its report are served.
  ASSERT_TRUE(publish(2 * n / 3, n));
  peer.Command(command_t::SOLVE, 1);
  ASSERT_TRUE(peer.WaitFor([&] { return !peer.calibrations().empty(); }, seconds(60)))
      << plumbd.Log();
  ASSERT_TRUE(WaitStatus(
      port,
      [](const nlohmann::json& s) {
        return s["calibration"].is_object() && s["calibration"]["report"].is_string();
      },
      seconds(90)))
      << plumbd.Log() << "\n"
      << Body(Get(port, "/api/status"));
  const nlohmann::json s = ApiStatus(port);
  EXPECT_TRUE(s["calibration"]["success"].get<bool>());
  EXPECT_EQ(s["calibration"]["calibration_id"],
            std::to_string(peer.calibrations()[0].calibration_id));
  int enough = 0;
  for (const auto& c : s["cameras"]) {
    const bool has = c["instants"].get<int64_t>() >= 60;
    EXPECT_EQ(c["phase"], has ? "enough" : "collecting") << c["id"];
    enough += has;
    EXPECT_GT(std::count_if(c["cells"].begin(), c["cells"].end(),
                            [](const nlohmann::json& v) { return v.get<int64_t>() > 0; }),
              5)
        << c["id"] << ": the coverage map is empty";
  }
  EXPECT_GT(enough, 0) << "no camera reached its target: the test shows no blue camera";
  const std::string report = Get(port, "/report");
  EXPECT_EQ(StatusCode(report), 200);
  EXPECT_NE(Body(report).find("<html"), std::string::npos);
  // The solve's input is kept beside it.
  EXPECT_EQ(::access((dir_ + "/state/current/observations.csv").c_str(), R_OK), 0);

  // The page after the solve, as the operator sees it.
  const std::string png = daemon_test::BinaryDir() + "/tests/daemon_live_test_page.png";
  std::remove(png.c_str());
  Chromium({"--screenshot=" + png, "--window-size=1280,1500", "--hide-scrollbars"}, url);
  std::error_code ec;
  EXPECT_GT(std::filesystem::file_size(png, ec), 10000u) << png;
  std::printf("screenshot: %s\n", png.c_str());
  EXPECT_TRUE(plumbd.Running()) << plumbd.Log();
}

// With a key file the page has the buttons; pressing start with a wrong key is refused (the
// page says why, nothing changes), with the right key it starts the collection.
TEST_F(DaemonLiveTest, ButtonsWithTheKeyStartTheCollectionAndAWrongKeyIsRefused) {
  if (::access("/usr/bin/chromium", X_OK) != 0) GTEST_SKIP() << "no /usr/bin/chromium";
  const auto room = MakeSimulatedRoom(10, 3, 0.3);
  const std::string key_text = "6f2b1c0e9d8a7b6c5d4e3f2a1b0c9d8e7f6a5b4c3d2e1f0a9b8c7d6e5f4a3b2c";
  const std::string key_file = dir_ + "/plumbd.key";
  std::ofstream(key_file) << key_text << "\n";
  ASSERT_EQ(::chmod(key_file.c_str(), 0600), 0);
  Child plumbd;
  const int port = StartDaemon(&plumbd, room.dataset.rig,
                               "security: {control_socket: none, key_file: " + key_file + "}\n");
  ASSERT_GT(port, 0) << plumbd.Log();
  ASSERT_EQ(ApiStatus(port)["state"], "idle");
  ChromiumPipe chromium;
  ASSERT_TRUE(chromium.Open(dir_ + "/chromium", dir_ + "/chromium.log",
                            "http://127.0.0.1:" + std::to_string(port) + "/"))
      << daemon_test::ReadFile(dir_ + "/chromium.log");
  // The buttons are shown and usable (127.0.0.1 is a secure context: Web Crypto is there).
  ASSERT_EQ(chromium.WaitFor("(c => document.readyState === 'complete' && !!c && !c.hidden && "
                             "!document.getElementById('command-start').disabled)("
                             "document.getElementById('commands'))",
                             seconds(10)),
            true);
  // Types `key` into the key field, presses "use key" and then "start"; the page's answer.
  auto press_start = [&](const std::string& key) {
    chromium.Evaluate(
        "document.getElementById('command-result').textContent = '';"
        "document.getElementById('command-key').value = " +
        nlohmann::json(key).dump() + "; document.getElementById('command-key-set').click();");
    chromium.WaitFor(
        "document.getElementById('command-key-state').textContent === "
        "'key set for this tab'",
        seconds(5));
    chromium.Evaluate("document.getElementById('command-start').click()");
    return chromium
        .WaitFor(
            "(t => t === 'start: sent' ? '' : t)("
            "document.getElementById('command-result').textContent)",
            seconds(10))
        .get<std::string>();
  };
  const std::string wrong = press_start("not the key of this daemon, 0123456789");
  EXPECT_NE(wrong.find("start refused (HTTP 403): wrong key"), std::string::npos) << wrong;
  EXPECT_EQ(chromium.Evaluate("document.getElementById('command-result').className"), "refused");
  EXPECT_EQ(ApiStatus(port)["state"], "idle");
  const std::string right = press_start(key_text);
  EXPECT_EQ(right, "start: collecting, hanging 0");
  EXPECT_TRUE(WaitStatus(
      port, [](const nlohmann::json& s) { return s["state"] == "collecting"; }, seconds(5)))
      << plumbd.Log();
  // The key itself is not kept by the page, only the derived HTTP key.
  const nlohmann::json stored = chromium.Evaluate("sessionStorage.getItem('plumbd-http-key')");
  ASSERT_TRUE(stored.is_string());
  EXPECT_EQ(stored.get<std::string>().size(), 64u);
  EXPECT_EQ(stored.get<std::string>().find(key_text), std::string::npos);
  EXPECT_NE(plumbd.Log().find("refused a message on POST /api/command (wrong key)"),
            std::string::npos)
      << plumbd.Log();
}

// What the page's poll (/api/status every second, "reconnecting" while it fails) sees across a
// restart of the daemon on its configured port: answers, refused connections while it is away,
// then the restarted daemon's status.
TEST_F(DaemonLiveTest, APollerGetsTheStatusAgainAfterTheDaemonRestarts) {
  const auto room = MakeSimulatedRoom(10, 3, 0.3);
  constexpr int kPort = 18471;  // Any port: the test has a network namespace of its own.
  const std::string yaml = daemon_test::SolverConfigYaml(
      room.dataset.rig, "live", "http: {port: " + std::to_string(kPort) + "}\n");
  auto has_state = [](const nlohmann::json& s) { return s.contains("state"); };
  int64_t first_utime = 0;
  {
    Child a;
    ASSERT_TRUE(StartPlumbd(&a, yaml));
    ASSERT_TRUE(WaitStatus(kPort, has_state, seconds(20))) << a.Log();
    first_utime = ApiStatus(kPort)["utime"].get<int64_t>();
    a.Signal(SIGTERM);
    ASSERT_GE(a.Wait(seconds(10)), 0) << a.Log();
  }
  EXPECT_EQ(RawHttp(kPort, "GET /api/status HTTP/1.1\r\nHost: x\r\n\r\n"), "");
  Child b;
  ASSERT_TRUE(StartPlumbd(&b, yaml, {}, "plumbd2.log"));
  ASSERT_TRUE(WaitStatus(
      kPort, [&](const nlohmann::json& s) { return s["utime"].get<int64_t>() > first_utime; },
      seconds(20)))
      << b.Log();
}

TEST_F(DaemonLiveTest, BadHttpRequestsAreRefusedAndTheDaemonLivesOn) {
  const auto room = MakeSimulatedRoom(20, 4, 0.3);
  Child plumbd;
  const int port = StartDaemon(&plumbd, room.dataset.rig, "");
  ASSERT_GT(port, 0) << plumbd.Log();
  struct Case {
    std::string what;
    std::string request;
    int lo, hi;  // Accepted status codes.
  };
  const std::string huge_line(20000, 'a');
  std::string many_headers;
  for (int i = 0; i < 40; ++i) {
    many_headers += "X-Filler-" + std::to_string(i) + ": " + std::string(400, 'b') + "\r\n";
  }
  const std::vector<Case> cases = {
      {"malformed request line", "GARBAGE\r\n\r\n", 400, 400},
      {"binary junk", std::string("\x16\x03\x01\x00\xa5\x01\x00\x00\xa1\x03\x03", 11) + "\r\n\r\n",
       400, 400},
      {"unknown path", "GET /nope HTTP/1.1\r\nHost: x\r\nConnection: close\r\n\r\n", 404, 404},
      {"path traversal", "GET /../../etc/passwd HTTP/1.1\r\nHost: x\r\nConnection: close\r\n\r\n",
       400, 404},
      {"POST",
       "POST /api/status HTTP/1.1\r\nHost: x\r\nConnection: close\r\nContent-Length: 2\r\n\r\n{}",
       405, 405},
      {"DELETE", "DELETE / HTTP/1.1\r\nHost: x\r\nConnection: close\r\n\r\n", 405, 405},
      {"huge header line",
       "GET / HTTP/1.1\r\nHost: x\r\nConnection: close\r\nX-Big: " + huge_line + "\r\n\r\n", 400,
       431},
      {"many headers", "GET / HTTP/1.1\r\nHost: x\r\nConnection: close\r\n" + many_headers + "\r\n",
       431, 431},
      {"huge body",
       "POST / HTTP/1.1\r\nHost: x\r\nConnection: close\r\nContent-Length: 1000000\r\n\r\n" +
           std::string(1000000, 'c'),
       413, 413},
      {"huge URI",
       "GET /" + std::string(100000, 'd') + " HTTP/1.1\r\nHost: x\r\nConnection: close\r\n\r\n",
       400, 431},
  };
  for (const Case& c : cases) {
    const std::string r = RawHttp(port, c.request);
    const int code = StatusCode(r);
    // A refused request may also be cut off without an answer (the connection is closed).
    if (code == 0) {
      ADD_FAILURE() << c.what << ": no HTTP answer";
      continue;
    }
    EXPECT_GE(code, c.lo) << c.what << ": " << r.substr(0, 300);
    EXPECT_LE(code, c.hi) << c.what << ": " << r.substr(0, 300);
    ASSERT_TRUE(plumbd.Running()) << c.what << "\n" << plumbd.Log();
  }
  // Still serving, status and page.
  const nlohmann::json s = ApiStatus(port);
  ASSERT_FALSE(s.is_null());
  ASSERT_FALSE(s.is_discarded());
  EXPECT_EQ(s["cameras"].size(), 8u);
  EXPECT_EQ(s["covisibility"].size(), 8u);
  EXPECT_EQ(s["state"], "idle");
  const std::string page = Get(port, "/");
  EXPECT_EQ(StatusCode(page), 200);
  EXPECT_EQ(Body(page).find("/*PLUMB_INITIAL_STATUS*/"), std::string::npos)
      << "the page is served without the status of the moment";
  EXPECT_EQ(StatusCode(Get(port, "/report")), 404);  // No solve yet.
}

// The camera turned by `angle_deg` about its own vertical image axis (a pan), centre kept.
sim::SimCamera Bumped(const sim::SimCamera& camera, double angle_deg) {
  sim::SimCamera out = camera;
  const Eigen::Quaterniond bump(Eigen::AngleAxisd(angle_deg * kDegToRad, Eigen::Vector3d::UnitY()));
  out.cam_from_world = Rigid3d(bump, Eigen::Vector3d::Zero()) * camera.cam_from_world;
  return out;
}

TEST_F(DaemonLiveTest, BumpedCameraIsFlaggedAndItsPoseRepublished) {
  constexpr int kCalibrationInstants = 300;
  constexpr int kWatchInstants = 500;
  constexpr int kBumped = 3;
  constexpr int kBumpAt = kCalibrationInstants + 100;
  constexpr double kNoisePx = 0.3;
  const auto room = MakeSimulatedRoom(kCalibrationInstants + kWatchInstants, 5, kNoisePx);
  const sim::SimCamera turned = Bumped(room.scene.cameras[kBumped], 0.2);
  const std::string bumped_id = turned.info.id;
  // Observations of the turned camera: exact projection plus noise, at the original times.
  std::mt19937_64 rng(17);
  std::normal_distribution<double> noise(0.0, kNoisePx);
  std::vector<bead_observation_t> messages;
  for (const bead_observation_t& m : room.messages) {
    const int64_t instant = static_cast<int64_t>(m.frame_sequence);
    if (m.camera_id != bumped_id || instant < kBumpAt) {
      messages.push_back(m);
      continue;
    }
    BeadObservation o = plumbd::ToBeadObservation(m);
    o.beads.clear();
    const sim::SimInstant& at = room.scene.instants[static_cast<size_t>(instant)];
    for (size_t b = 0; b < at.beads_in_world.size(); ++b) {
      Eigen::Vector2d uv;
      if (!turned.intrinsics.Project(turned.cam_from_world * at.beads_in_world[b], &uv)) continue;
      if (uv.x() < 0 || uv.y() < 0 || uv.x() > turned.info.width - 1 ||
          uv.y() > turned.info.height - 1) {
        continue;
      }
      DetectedBead d;
      d.bead = static_cast<int>(b);
      d.uv = uv + Eigen::Vector2d(noise(rng), noise(rng));
      d.sigma_px = kNoisePx;
      d.quality = 1.0f;
      o.beads.push_back(d);
    }
    if (o.beads.size() >= 3) messages.push_back(plumbd::ToLcm(o, m.source, m.hanging, 1));
  }
  ASSERT_EQ(room.scene.instants[kBumpAt].id.value(), kBumpAt);

  Child plumbd;
  const int port = StartDaemon(&plumbd, room.dataset.rig,
                               "collection: {auto_solve: false, start_on_boot: true}\n");
  ASSERT_GT(port, 0) << plumbd.Log();
  Peer peer;
  ASSERT_TRUE(peer.good());
  size_t next = 0;
  while (next < messages.size() &&
         static_cast<int64_t>(messages[next].frame_sequence) < kCalibrationInstants) {
    peer.Publish("PLUMB_OBSERVATIONS", messages[next++]);
    peer.lcm().handleTimeout(0);
  }
  ASSERT_TRUE(WaitStatus(
      port,
      [&](const nlohmann::json& s) {
        int64_t frames = 0;
        for (const auto& c : s["cameras"]) frames += c["frames"].get<int64_t>();
        return frames == static_cast<int64_t>(next);
      },
      seconds(10)))
      << plumbd.Log();
  peer.Command(command_t::SOLVE, 1);
  ASSERT_TRUE(peer.WaitFor([&] { return !peer.calibrations().empty(); }, seconds(60)))
      << plumbd.Log();
  const calibration_t first = peer.calibrations()[0];
  ASSERT_NE(first.status, +calibration_t::STATUS_FAILED) << plumbd.Log();
  ASSERT_TRUE(WaitStatus(
      port, [](const nlohmann::json& s) { return s["watch"]["active"].get<bool>(); }, seconds(5)));

  // The rest of the run, at the pace of a 60 Hz room (the watch runs in the main loop).
  for (; next < messages.size(); ++next) {
    peer.Publish("PLUMB_OBSERVATIONS", messages[next]);
    peer.lcm().handleTimeout(0);
    if (next % 8 == 0) std::this_thread::sleep_for(milliseconds(2));
  }
  ASSERT_TRUE(peer.WaitFor(
      [&] {
        return peer.calibrations().size() >= 2 &&
               peer.calibrations().back().calibration_id != first.calibration_id;
      },
      seconds(20)))
      << plumbd.Log() << "\n"
      << Body(Get(port, "/api/status"));
  const calibration_t repaired = peer.calibrations().back();
  EXPECT_GT(repaired.calibration_id, first.calibration_id);
  std::string reason;
  for (const std::string& w : repaired.warnings) {
    if (w.find("moved by") != std::string::npos) reason = w;
  }
  EXPECT_NE(reason.find("camera " + bumped_id + " moved by 0.2"), std::string::npos)
      << "warnings: " << ::testing::PrintToString(repaired.warnings);
  EXPECT_NE(reason.find("re-solved against the others"), std::string::npos) << reason;

  // Only the bumped camera changed; it is within its reported uncertainty of the truth.
  ASSERT_EQ(repaired.num_cameras, first.num_cameras);
  int index = -1;
  for (int i = 0; i < repaired.num_cameras; ++i) {
    const size_t k = static_cast<size_t>(i);
    if (repaired.intrinsics[k].camera_id == bumped_id) {
      index = i;
      continue;
    }
    for (int j = 0; j < 4; ++j) {
      EXPECT_EQ(repaired.poses[k].q_cam_from_world[j], first.poses[k].q_cam_from_world[j])
          << repaired.intrinsics[k].camera_id;
    }
    for (int j = 0; j < 3; ++j) {
      EXPECT_EQ(repaired.poses[k].t_cam_from_world[j], first.poses[k].t_cam_from_world[j]);
    }
  }
  ASSERT_GE(index, 0);
  const camera_pose_t& p = repaired.poses[static_cast<size_t>(index)];
  const Eigen::Quaterniond q(p.q_cam_from_world[0], p.q_cam_from_world[1], p.q_cam_from_world[2],
                             p.q_cam_from_world[3]);
  const Eigen::AngleAxisd e(q.normalized() * turned.cam_from_world.rotation.conjugate());
  const Eigen::Vector3d error = e.angle() * e.axis();
  // The repair's rotation covariance plus the published calibration's for this camera (the
  // anchors carry the world frame's error), as in pose_watch_test.
  Eigen::Matrix3d cov;
  for (int r = 0; r < 3; ++r) {
    for (int k = 0; k < 3; ++k) {
      cov(r, k) =
          p.covariance[6 * r + k] + first.poses[static_cast<size_t>(index)].covariance[6 * r + k];
    }
  }
  const double z2 = error.dot(cov.inverse() * error);
  std::printf("repaired %s: rotation error %.4f deg, z2 %.2f; %s\n", bumped_id.c_str(),
              error.norm() / kDegToRad, z2, reason.c_str());
  EXPECT_LT(z2, ChiSquareQuantile(3.0, 0.999)) << "rotation error " << error.norm() / kDegToRad;

  // The page and the status say which camera moved, and only that one.
  const nlohmann::json s = ApiStatus(port);
  ASSERT_FALSE(s.is_null()) << Get(port, "/api/status").substr(0, 2000) << plumbd.Log();
  for (const auto& c : s["cameras"]) {
    EXPECT_EQ(c["phase"] == "moved", c["id"] == bumped_id) << c["id"] << " " << c["moved"];
  }
  // The status warns (the status after the publication may come a moment later).
  auto warned = [&] {
    auto status = peer.LastStatus("live");
    if (!status) return false;
    for (const std::string& w : status->warnings) {
      if (w.find(bumped_id + " moved") != std::string::npos) return true;
    }
    return false;
  };
  EXPECT_TRUE(peer.WaitFor(warned, seconds(5)))
      << ::testing::PrintToString(peer.LastStatus("live")->warnings);
  // Saved like a solve's calibration (written just after the LCM message is sent).
  const auto end = std::chrono::steady_clock::now() + seconds(5);
  while (daemon_test::ReadFile(dir_ + "/state/calibration.json").find("moved by") ==
             std::string::npos &&
         std::chrono::steady_clock::now() < end) {
    std::this_thread::sleep_for(milliseconds(50));
  }
  EXPECT_NE(daemon_test::ReadFile(dir_ + "/state/calibration.json").find("moved by"),
            std::string::npos);
  EXPECT_TRUE(plumbd.Running());
}

}  // namespace
}  // namespace plumb
