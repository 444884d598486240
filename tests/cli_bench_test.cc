// End-to-end tests of `parvis bench`: the JSON header and every table's columns with one timed
// call per cell (--reps 1, about 2 s in all on a 2-vCPU VM), the paper's figures in the
// paper_* columns, the Markdown layout, and exit 2 with a clear message for bad arguments.
#include <gtest/gtest.h>

#include <nlohmann/json.hpp>
#include <string>

#include "test_util.h"

namespace parvis {
namespace {

using parvis::testing::Contains;
using parvis::testing::RunParvis;

TEST(CliBench, EveryTableInJsonWithThePapersFiguresBeside) {
  const auto r = RunParvis("bench --quick --reps 1 --threads 2 --json");
  ASSERT_EQ(r.rc, 0) << r.err;
  const auto j = nlohmann::json::parse(r.out);
  for (const char* key :
       {"command", "version", "date_utc", "cpu", "cpus_available", "simd_target", "kernel_targets",
        "threads", "quick", "reps", "load_average_start", "load_average_end", "wall_s", "tables"}) {
    EXPECT_TRUE(j.contains(key)) << key;
  }
  EXPECT_EQ(j["threads"], 2);
  EXPECT_FALSE(j["simd_target"].get<std::string>().empty());
  if (!j["load_average_start"].is_null()) {
    EXPECT_EQ(j["load_average_start"].size(), 3u);
  }
  ASSERT_EQ(j["tables"].size(), 6u);
  const char* names[] = {"harris", "ssd", "mpds", "ransac", "hog", "cores"};
  const size_t rows[] = {10, 12, 3, 5, 2, 2};
  for (size_t i = 0; i < 6; ++i) {
    const auto& t = j["tables"][i];
    EXPECT_EQ(t["name"], names[i]);
    ASSERT_EQ(t["rows"].size(), rows[i]) << names[i];
    for (const auto& row : t["rows"]) {
      for (const auto& c : t["columns"]) EXPECT_TRUE(row.contains(c.get<std::string>())) << c;
    }
  }
  // Table 1, 352x288 HCD_3x3: the paper's 0.8 ms beside a positive latency with corners.
  const auto& h = j["tables"][0]["rows"][2];
  EXPECT_EQ(h["size"], "352x288");
  EXPECT_EQ(h["window"], 3);
  EXPECT_EQ(h["paper_latency_ms"], 0.8);
  EXPECT_GT(h["latency_ms"].get<double>(), 0.0);
  EXPECT_GT(h["corners"].get<int>(), 100);
  // Table 4 reuses Table 3's 1280x720, D = 32 cells; the CSX column is Table 3's row.
  const auto& ssd32 = j["tables"][1]["rows"][7];
  EXPECT_EQ(ssd32["size"], "1280x720");
  EXPECT_EQ(ssd32["disparities"], 32);
  EXPECT_EQ(j["tables"][2]["rows"][0]["mpds"], ssd32["mpds"]);
  EXPECT_EQ(j["tables"][2]["rows"][0]["paper_csx_mpds"], 1032);
  EXPECT_TRUE(j["tables"][3]["rows"][2]["latency_ms"].is_null());  // memory overhead: no step
  EXPECT_EQ(j["tables"][4]["rows"][1]["workers"], 2);
  EXPECT_EQ(j["tables"][5]["rows"][1]["cores"], 2);
  EXPECT_EQ(j["tables"][5]["paper_points"].size(), 4u);
}

TEST(CliBench, MarkdownHeaderAndTable) {
  const auto r = RunParvis("bench --tables harris,ransac --reps 1 --threads 1");
  ASSERT_EQ(r.rc, 0) << r.err;
  for (const char* part :
       {"# parvis bench", "- machine: ", "- SIMD target: ", "- threads: 1", "- load average",
        "## Harris corners", "| size | window |", "| 1280x720 | 5 | 10.9 |", "## P-RANSAC",
        "| model generation | 2.05 |"}) {
    EXPECT_TRUE(Contains(r.out, part)) << part << "\n" << r.out;
  }
  EXPECT_FALSE(Contains(r.out, "## SSD"));
}

TEST(CliBench, BadArgumentsExitTwoWithAMessage) {
  struct Case {
    const char* args;
    const char* needle;
  };
  const Case cases[] = {
      {"bench --tables harris,foo", "unknown table 'foo'"},
      {"bench --tables harris,harris", "'harris' given twice"},
      {"bench --threads -1", "--threads must be in [0, 256]"},
      {"bench --reps 5000", "--reps must be in [1, 1000]"},
      {"bench --reps -2", "--reps must be in [1, 1000]"},
      {"bench --reps x", "--reps"},
  };
  for (const Case& c : cases) {
    const auto r = RunParvis(c.args);
    EXPECT_EQ(r.rc, 2) << c.args;
    EXPECT_TRUE(Contains(r.err, c.needle)) << c.args << ": " << r.err;
  }
}

}  // namespace
}  // namespace parvis
