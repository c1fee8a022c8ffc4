// SPDX-License-Identifier: Apache-2.0
// The freeze of released LCM types (proto/README.md): every type of every release in
// proto/released/ keeps its fingerprint and its constants in the current type that carries it,
// and proto/released/fingerprints.txt records exactly what those files give.
#include <gtest/gtest.h>

#include <cinttypes>
#include <cstdio>
#include <fstream>
#include <map>
#include <regex>
#include <set>
#include <sstream>
#include <string>
#include <vector>

#include "lcm_type_registry.h"

namespace plumb {
namespace {

using lcm_registry::kCurrentTypes;
using lcm_registry::kReleasedTypes;
using lcm_registry::LcmType;

constexpr char kPolicy[] =
    "Released LCM types are frozen: a client compares the message's 8-byte fingerprint with its "
    "own before it decodes anything, so a type whose fields changed is undecodable for every "
    "client built from the released .lcm (this happened to status_t after release 1). Undo the "
    "change and put the new content in a new type on a new channel (e.g. status_v3_t on "
    "PLUMB_STATUS_V3), published beside the old one for the deprecation period; see "
    "proto/README.md.";

std::string Hex(int64_t fingerprint) {
  char text[19];
  std::snprintf(text, sizeof(text), "0x%016" PRIx64, static_cast<uint64_t>(fingerprint));
  return text;
}

struct Row {
  int line = 0;
  std::string release, type, fingerprint, kept_by;
};

std::vector<Row> ReadTable() {
  std::vector<Row> rows;
  std::ifstream in(lcm_registry::kFingerprintTable);
  EXPECT_TRUE(in) << "cannot read " << lcm_registry::kFingerprintTable;
  std::string line;
  for (int n = 1; std::getline(in, line); ++n) {
    if (line.empty() || line[0] == '#') {
      continue;
    }
    std::istringstream fields(line);
    Row r;
    r.line = n;
    std::string extra;
    if (!(fields >> r.release >> r.type >> r.fingerprint >> r.kept_by) || (fields >> extra)) {
      ADD_FAILURE() << lcm_registry::kFingerprintTable << ":" << n
                    << ": expected 'release type fingerprint kept_by', got '" << line << "'";
      continue;
    }
    rows.push_back(r);
  }
  return rows;
}

const LcmType* FindCurrent(const std::string& name) {
  for (const LcmType& t : kCurrentTypes) {
    if (name == t.name) {
      return &t;
    }
  }
  return nullptr;
}

std::string ReadFile(const std::string& path) {
  std::ifstream in(path);
  std::ostringstream text;
  text << in.rdbuf();
  return text.str();
}

// The constants of an .lcm file, name -> "type value" (comments removed).
std::map<std::string, std::string> Constants(const std::string& lcm_file) {
  const std::string text =
      std::regex_replace(ReadFile(lcm_file), std::regex("//[^\n]*"), std::string());
  const std::regex constant(R"(const\s+(\w+)\s+(\w+)\s*=\s*([^;]+?)\s*;)");
  std::map<std::string, std::string> out;
  for (auto it = std::sregex_iterator(text.begin(), text.end(), constant);
       it != std::sregex_iterator(); ++it) {
    out[(*it)[2]] = (*it)[1].str() + " " + (*it)[3].str();
  }
  return out;
}

TEST(LcmFreeze, FingerprintTableRecordsEveryReleasedFile) {
  const std::vector<Row> rows = ReadTable();
  std::set<std::pair<std::string, std::string>> files;
  for (const LcmType& t : kReleasedTypes) {
    files.insert({t.release, t.name});
    const Row* row = nullptr;
    for (const Row& r : rows) {
      if (r.release == t.release && r.type == t.name) {
        row = &r;
      }
    }
    if (row == nullptr) {
      ADD_FAILURE() << t.lcm_file << " has no row in " << lcm_registry::kFingerprintTable
                    << "; when a release is made, record it: '" << t.release << "  " << t.name
                    << "  " << Hex(t.fingerprint()) << "  " << t.name << "'";
      continue;
    }
    EXPECT_EQ(row->fingerprint, Hex(t.fingerprint()))
        << t.lcm_file << " gives another fingerprint than line " << row->line << " of "
        << lcm_registry::kFingerprintTable
        << " records: the files of proto/released/ are the record of what that release's "
           "clients decode and never change.";
  }
  for (const Row& r : rows) {
    EXPECT_TRUE(files.count({r.release, r.type}))
        << lcm_registry::kFingerprintTable << ":" << r.line << ": no file proto/released/"
        << r.release << "/" << r.type << ".lcm";
  }
}

TEST(LcmFreeze, CurrentTypesKeepTheReleasedFingerprints) {
  const std::vector<Row> rows = ReadTable();
  ASSERT_FALSE(rows.empty());
  for (const Row& r : rows) {
    const LcmType* current = FindCurrent(r.kept_by);
    if (current == nullptr) {
      ADD_FAILURE() << "release " << r.release << "'s " << r.type << " is kept by " << r.kept_by
                    << " (" << lcm_registry::kFingerprintTable << ":" << r.line << "), but proto/"
                    << r.kept_by << ".lcm does not exist. " << kPolicy;
      continue;
    }
    EXPECT_EQ(Hex(current->fingerprint()), r.fingerprint)
        << current->lcm_file << ": plumb." << r.kept_by << " has another fingerprint than the "
        << r.type << " that release " << r.release << " published. " << kPolicy;
  }
}

TEST(LcmFreeze, ReleasedConstantsKeepTheirValues) {
  for (const Row& r : ReadTable()) {
    const LcmType* current = FindCurrent(r.kept_by);
    if (current == nullptr) {
      continue;  // Reported by CurrentTypesKeepTheReleasedFingerprints.
    }
    std::string released_file;
    for (const LcmType& t : kReleasedTypes) {
      if (r.release == t.release && r.type == t.name) {
        released_file = t.lcm_file;
      }
    }
    if (released_file.empty()) {
      continue;  // Reported by FingerprintTableRecordsEveryReleasedFile.
    }
    const auto now = Constants(current->lcm_file);
    for (const auto& [name, value] : Constants(released_file)) {
      auto it = now.find(name);
      EXPECT_TRUE(it != now.end() && it->second == value)
          << current->lcm_file << ": constant " << name << " (" << value << " in release "
          << r.release << ") is " << (it == now.end() ? "gone" : "now " + it->second)
          << ". Constants are not part of the fingerprint, but clients of that release still "
             "send and read the old values: add new values, never renumber or remove one.";
    }
  }
}

TEST(LcmFreeze, CurrentTypesHaveDistinctFingerprints) {
  std::map<int64_t, std::string> seen;
  for (const LcmType& t : kCurrentTypes) {
    const auto [it, fresh] = seen.emplace(t.fingerprint(), t.name);
    EXPECT_TRUE(fresh) << t.name << " and " << it->second << " have the same fields, hence the "
                       << "same fingerprint " << Hex(t.fingerprint())
                       << ": a message of one decodes as the other.";
  }
  for (const auto& [fingerprint, name] : seen) {
    std::printf("%-22s %s\n", name.c_str(), Hex(fingerprint).c_str());
  }
}

}  // namespace
}  // namespace plumb
