// Machine::Open on fake sysfs roots and the knob applier's write-on-change rule.
#include "parvis/pipeline/machine.h"

#include <gtest/gtest.h>

#include <string>
#include <vector>

#include "test_util.h"

namespace parvis {
namespace {

TEST(Machine, AnEmptySysfsRootHasNoKnobNoSensorAndSaysWhy) {
  parvis::testing::TempDir root;
  auto m = Machine::Open({.sysfs_root = root.path().string(), .threads = 2});
  ASSERT_TRUE(m.ok()) << m.status().ToString();
  EXPECT_EQ(m->executor->NumWorkers(), 2);
  EXPECT_EQ(m->knob, nullptr);
  EXPECT_EQ(m->sensor, nullptr);
  EXPECT_FALSE(m->knob_note.empty());
  EXPECT_FALSE(m->sensor_note.empty());
  EXPECT_EQ(m->Space().max_cores, 2);
  EXPECT_TRUE(m->Space().freq_khz.empty());
}

TEST(Machine, BadOptionsNameTheOption) {
  parvis::testing::TempDir root;
  auto neg = Machine::Open({.sysfs_root = root.path().string(), .threads = -1});
  EXPECT_NE(neg.status().message().find("--threads"), std::string::npos);
  auto missing = Machine::Open({.sysfs_root = (root.path() / "nope").string()});
  EXPECT_EQ(missing.status().code(), StatusCode::kNotFound);
  EXPECT_NE(missing.status().message().find("--sysfs-root"), std::string::npos);
  // One CPU and no cpufreq: the manager's plan needs two core counts; an explicit --threads 1
  // is refused rather than exceeded, an automatic count gets a second worker with a note.
  auto one = Machine::Open({.sysfs_root = root.path().string(), .threads = 1,
                            .for_manager = true});
  ASSERT_FALSE(one.ok());
  EXPECT_NE(one.status().message().find("--threads 1"), std::string::npos);
  auto fixed = Machine::Open({.sysfs_root = root.path().string(), .threads = 1,
                              .want_frequency_knob = false});
  ASSERT_TRUE(fixed.ok());
  EXPECT_NE(fixed->knob_note.find("--policy fixed"), std::string::npos);
}

class CountingKnob final : public rtm::FrequencyKnob {
 public:
  std::vector<int> AvailableKhz() const override { return {1000000, 2000000}; }
  Status SetKhz(int khz) override {
    set.push_back(khz);
    return Status::Ok();
  }
  Result<int> CurrentKhz() const override { return set.empty() ? 0 : set.back(); }
  Status Restore() override { return Status::Ok(); }
  std::vector<int> set;
};

TEST(KnobApplier, WritesTheFrequencyOnlyWhenItChanges) {
  auto ex = Executor::Create({.num_workers = 3});
  ASSERT_TRUE(ex.ok());
  CountingKnob knob;
  KnobApplier apply(**ex, &knob);
  ASSERT_TRUE(apply.Apply({2, 1000000}).ok());
  ASSERT_TRUE(apply.Apply({3, 1000000}).ok());
  ASSERT_TRUE(apply.Apply({1, 2000000}).ok());
  ASSERT_TRUE(apply.Apply({1, 2000000}).ok());
  EXPECT_EQ(knob.set, (std::vector<int>{1000000, 2000000}));
  EXPECT_EQ(apply.frequency_writes(), 2);
  EXPECT_EQ((*ex)->ActiveWorkers(), 1);
  EXPECT_FALSE(apply.Apply({4, 1000000}).ok());  // more cores than workers
  KnobApplier none(**ex, nullptr);
  EXPECT_FALSE(none.Apply({1, 1000000}).ok());   // a frequency without a knob
  EXPECT_TRUE(none.Apply({2, 0}).ok());
}

}  // namespace
}  // namespace parvis
