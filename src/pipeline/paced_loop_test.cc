// PacedLoop with a hand-driven clock: the fake kernel moves the clock by its latency, so pacing,
// lateness, drops and queueing are checked exactly, with no real time involved.
#include "parvis/pipeline/paced_loop.h"

#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <string>
#include <vector>

#include "test_util.h"

namespace parvis {
namespace {

class FakeKernel final : public Kernel {
 public:
  FakeKernel(rtm::ManualClock& clock, double latency_s) : latency_s_(latency_s), clock_(clock) {}
  const char* name() const override { return "fake"; }
  bool stereo() const override { return false; }
  Status Prepare(int width, int height) override {
    w_ = width, h_ = height, ++prepares;
    return Status::Ok();
  }
  Status Run(const FrameView& frame, Executor&) override {
    PARVIS_RETURN_IF_ERROR(CheckFrameFits(frame, name(), false, w_, h_));
    clock_.AdvanceS(latency_s_);
    ran.push_back(frame.index);
    return Status::Ok();
  }
  Result<std::vector<std::string>> WriteOutputs(const std::string&) const override {
    return std::vector<std::string>{};
  }
  double latency_s_;
  std::vector<int64_t> ran;  // frame indices, the warm-up included
  int prepares = 0;

 private:
  rtm::ManualClock& clock_;
  int w_ = 0, h_ = 0;
};

struct Rig {
  explicit Rig(double latency_s) : kernel(clock, latency_s) {
    machine.executor = std::move(*Executor::Create({.num_workers = 2}));
    frame = std::move(*Image<uint8_t>::Create(8, 8));
  }
  std::unique_ptr<PacedLoop> Loop(LoopOptions o) {
    if (!o.target.fps && o.target.schedule.empty()) o.target.fps = 10;
    if (o.policy.kind == rtm::PolicyKind::kManager) o.policy.kind = rtm::PolicyKind::kFixed;
    o.trace = &ring;
    auto loop = PacedLoop::Create(kernel, machine, clock, o);
    EXPECT_TRUE(loop.ok()) << loop.status().ToString();
    return std::move(*loop);
  }
  FrameView View(int64_t index) const {
    FrameView v = FrameView::Mono(frame.cview());
    v.index = index;
    return v;
  }
  rtm::ManualClock clock;
  FakeKernel kernel;
  Machine machine;
  Image<uint8_t> frame;
  RingTraceSink ring{1000};
};

TEST(PacedLoop, AFrameEndingAfterItsDeadlineIsLateAnEarlyOneWaits) {
  Rig rig(0.040);
  auto loop = rig.Loop({});
  auto a = loop->Push(rig.View(0));
  ASSERT_TRUE(a.ok() && a->record);
  EXPECT_FALSE(a->record->late);
  EXPECT_EQ(rig.kernel.prepares, 1);
  EXPECT_EQ(rig.kernel.ran.size(), 2u);  // the untimed warm-up, then the frame
  rig.kernel.latency_s_ = 0.150;         // a slow frame at 10 fps
  auto b = loop->Push(rig.View(1));
  ASSERT_TRUE(b.ok() && b->record);
  EXPECT_DOUBLE_EQ(b->record->time_s, 0.1);  // waited for its slot
  EXPECT_TRUE(b->record->late);
  rig.kernel.latency_s_ = 0.040;
  auto c = loop->Push(rig.View(2));
  EXPECT_NEAR(c->record->time_s, 0.25, 1e-12);  // right after the late one: no catching up
  EXPECT_FALSE(c->record->late);
  ASSERT_TRUE(loop->Finish().ok());
  EXPECT_EQ(loop->summary().frames, 3);
  EXPECT_EQ(loop->summary().late_frames, 1);
  EXPECT_EQ(rig.ring.written(), 3);
}

TEST(PacedLoop, WaitModeNeverDropsAndPacesFramesPushedAtOnce) {
  Rig rig(0.020);
  auto loop = rig.Loop({.overflow = Overflow::kWait});
  for (int i = 0; i < 5; ++i) {
    auto r = loop->Push(rig.View(i));
    ASSERT_TRUE(r.ok() && r->record);
    EXPECT_NEAR(r->record->time_s, 0.1 * i, 1e-12);
    EXPECT_EQ(r->record->dropped, 0);
  }
  ASSERT_TRUE(loop->Finish().ok());
  EXPECT_EQ(loop->summary().dropped_frames, 0);
  EXPECT_NEAR(loop->summary().achieved_fps, 10, 1e-9);
}

// A 100 fps camera (the caller's clock moves 10 ms between pushes) into a 10 fps target.
void Camera(Rig& rig, PacedLoop& loop, int frames, std::vector<int64_t>& processed) {
  for (int i = 0; i < frames; ++i) {
    auto r = loop.Push(rig.View(i));
    ASSERT_TRUE(r.ok()) << r.status().ToString();
    ASSERT_TRUE(r->frame_error.ok());
    if (r->record) processed.push_back(r->record->frame);
    rig.clock.AdvanceS(0.010);
  }
}

TEST(PacedLoop, DropOldestKeepsTheNewestFrameAndCountsTheRest) {
  Rig rig(0.020);
  auto loop = rig.Loop({.overflow = Overflow::kDropOldest, .queue_frames = 1});
  std::vector<int64_t> processed;
  Camera(rig, *loop, 100, processed);
  const int sleeps = rig.clock.sleeps();
  EXPECT_LT(processed.size(), 20u);
  ASSERT_TRUE(loop->Finish().ok());
  EXPECT_EQ(sleeps, 0);  // Push never waited: the camera's thread is never held for a slot
  const LoopSummary& s = loop->summary();
  EXPECT_EQ(s.frames + s.dropped_frames, 100);  // every frame processed or counted as dropped
  // One frame per 100 ms slot of the camera's time (its 10 ms per frame plus the 20 ms kernels
  // that ran on its thread), and one more from Finish at most.
  const double slots = rig.clock.NowS() / 0.1;
  EXPECT_GE(s.frames, slots - 1);
  EXPECT_LE(s.frames, slots + 2);
  int64_t dropped_in_records = 0;
  for (const FrameRecord& r : rig.ring.Records()) dropped_in_records += r.dropped;
  EXPECT_EQ(dropped_in_records, s.dropped_frames);
  for (const FrameRecord& r : rig.ring.Records()) EXPECT_FALSE(r.late);
  for (size_t i = 1; i < processed.size(); ++i) EXPECT_GT(processed[i], processed[i - 1]);
}

TEST(PacedLoop, QueueUpToNHoldsFramesInOrderAndDropsTheOldestBeyond) {
  Rig rig(0.020);
  auto loop = rig.Loop({.overflow = Overflow::kDropOldest, .queue_frames = 3});
  // Five frames before the second slot: frame 0 is processed at once, 1-4 arrive in its slot;
  // the queue holds 3, so frame 1 is dropped.
  std::vector<int64_t> processed;
  for (int i = 0; i < 5; ++i) {
    auto r = loop->Push(rig.View(i));
    ASSERT_TRUE(r.ok());
    if (i > 0) {
      EXPECT_TRUE(r->queued);
    }
    if (r->record) processed.push_back(r->record->frame);
  }
  EXPECT_EQ(loop->summary().dropped_frames, 1);
  ASSERT_TRUE(loop->Finish().ok());  // the waiting frames, paced
  std::vector<int64_t> order;
  for (const FrameRecord& r : rig.ring.Records()) order.push_back(r.frame);
  EXPECT_EQ(order, (std::vector<int64_t>{0, 2, 3, 4}));
  EXPECT_EQ(rig.ring.Records()[1].dropped, 1);
  EXPECT_NEAR(rig.ring.Records()[3].time_s, 0.3, 1e-12);
}

TEST(PacedLoop, AStopRequestEndsTheStreamBeforeTheNextFrame) {
  Rig rig(0.020);
  volatile std::sig_atomic_t stop = 0;
  auto loop = rig.Loop({.stop = &stop});
  ASSERT_TRUE(loop->Push(rig.View(0))->record);
  stop = 1;
  auto r = loop->Push(rig.View(1));
  ASSERT_TRUE(r.ok());
  EXPECT_TRUE(r->stopped);
  EXPECT_FALSE(r->record);
  EXPECT_EQ(loop->summary().frames, 1);
}

TEST(PacedLoop, AFrameOfAnotherSizeIsAFrameErrorAndTheLoopGoesOn) {
  Rig rig(0.020);
  auto loop = rig.Loop({});
  ASSERT_TRUE(loop->Push(rig.View(0))->record);
  const Image<uint8_t> other = std::move(*Image<uint8_t>::Create(9, 8));
  auto bad = loop->Push(FrameView::Mono(other.cview()));
  ASSERT_TRUE(bad.ok());
  EXPECT_NE(bad->frame_error.message().find("9x8"), std::string::npos);
  EXPECT_TRUE(loop->Push(rig.View(2))->record);
  EXPECT_EQ(loop->summary().frames, 2);
}

TEST(PacedLoop, TheManagerTrainsFirstAndTheSummaryStartsAfterIt) {
  Rig rig(0.010);
  LoopOptions o;
  o.target.fps = 20;
  o.trace = &rig.ring;
  auto loop = PacedLoop::Create(rig.kernel, rig.machine, rig.clock, o);  // the manager
  ASSERT_TRUE(loop.ok()) << loop.status().ToString();
  for (int i = 0; i < 20; ++i) ASSERT_TRUE((*loop)->Push(rig.View(i)).ok());
  const LoopSummary& s = (*loop)->summary();
  EXPECT_GT(s.train_frames, 0);
  EXPECT_EQ(s.train_frames + s.stream_frames, 20);
  EXPECT_TRUE(rig.ring.Records().front().training);
  EXPECT_FALSE(rig.ring.Records().back().training);
}

TEST(PacedLoop, BadOptionsAreRefusedBeforeAnyFrame) {
  Rig rig(0.01);
  auto err = [&](LoopOptions o) {
    auto loop = PacedLoop::Create(rig.kernel, rig.machine, rig.clock, o);
    EXPECT_FALSE(loop.ok());
    return loop.ok() ? std::string() : loop.status().message();
  };
  EXPECT_NE(err({}).find("give the target once"), std::string::npos);
  EXPECT_NE(err({.target = {.fps = 10, .schedule = {{0, 5}}}}).find("give the target once"),
            std::string::npos);
  EXPECT_NE(err({.target = {.fps = 10}, .queue_frames = 0}).find("queue_frames"),
            std::string::npos);
  EXPECT_NE(err({.target = {.fps = 10, .depth = rtm::DepthTargetRule{10, 2, 5, 95}}})
                .find("stereo"),
            std::string::npos);
  EXPECT_NE(err({.policy = {.power_cap_w = 5.0}, .target = {.fps = 10}}).find("power sensor"),
            std::string::npos);
  EXPECT_EQ(rig.kernel.prepares, 0);
}

TEST(CsvTraceSink, WritesHeaderAndRowsAndPublishesOnFinish) {
  parvis::testing::TempDir dir;
  const std::string path = (dir.path() / "t.csv").string();
  {
    CsvTraceSink never(path);
  }
  EXPECT_FALSE(std::filesystem::exists(path));  // no record: no file
  CsvTraceSink sink(path);
  FrameRecord r;
  r.frame = 3, r.file = "a,\"b\".png", r.latency_ms = 10, r.target_fps = 5, r.slot_ms = 200;
  ASSERT_TRUE(sink.Write(r).ok());
  EXPECT_TRUE(std::filesystem::exists(path + ".partial"));
  ASSERT_TRUE(sink.Finish().ok());
  std::ifstream in(path);
  std::string header, line;
  std::getline(in, header);
  std::getline(in, line);
  EXPECT_EQ(header + "\n", TraceCsvHeader());
  EXPECT_EQ(line.rfind("3,\"a,\"\"b\"\".png\",", 0), 0u) << line;
}

TEST(RingTraceSink, KeepsOnlyTheNewest) {
  RingTraceSink ring(10);
  for (int i = 0; i < 1000; ++i) {
    FrameRecord r;
    r.frame = i;
    ASSERT_TRUE(ring.Write(r).ok());
  }
  ASSERT_EQ(ring.Records().size(), 10u);
  EXPECT_EQ(ring.Records().front().frame, 990);
  EXPECT_EQ(ring.Records().back().frame, 999);
  EXPECT_EQ(ring.written(), 1000);
}

}  // namespace
}  // namespace parvis
