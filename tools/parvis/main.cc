// parvis: command-line front end of the library. The only place that parses arguments or prints.
#include <cstdio>
#include <cstdlib>
#include <exception>
#include <iostream>
#include <new>

#include "commands.h"
#include "parvis/core/executor.h"
#include "parvis/core/simd.h"

namespace parvis::cli {

void AddInfoCommand(CLI::App& app, std::vector<Command>& commands) {
  auto json = std::make_shared<bool>(false);
  CLI::App* info = app.add_subcommand("info", "Show the SIMD target and CPUs parvis will use");
  info->add_flag("--json", *json, "Print JSON");
  commands.push_back({info, [json] {
                        const Json j = {{"version", PARVIS_VERSION},
                                        {"simd_target", SimdTargetName()},
                                        {"kernel_targets", KernelTargetsJson(AllKernels())},
                                        {"cpus", AvailableCpuCount()}};
                        if (*json) {
                          PrintJson(j);
                        } else {
                          std::printf("parvis %s, SIMD target %s, %d CPUs available\n"
                                      "kernel targets: %s\n",
                                      PARVIS_VERSION, SimdTargetName(), AvailableCpuCount(),
                                      KernelTargetsText(AllKernels()).c_str());
                        }
                        return kExitOk;
                      }});
}

}  // namespace parvis::cli

int main(int argc, char** argv) {
  using namespace parvis::cli;
  // An exception escaping a worker thread cannot reach main's handler: say so, then abort, whose
  // SIGABRT the cpufreq knob's restore handler catches (runtime/cpufreq.h).
  std::set_terminate([] {
    std::fputs("parvis: internal error: std::terminate (an exception escaped a worker thread or a noexcept function)\n", stderr);
    std::abort();
  });
  CLI::App app{"parvis: fast parallel embedded-vision kernels with a power-aware run-time manager"};
  app.require_subcommand(1);
  app.set_version_flag("--version", PARVIS_VERSION);
  std::vector<Command> commands;
  AddInfoCommand(app, commands);
  AddEvalCommands(app, commands);
  AddRtmCommands(app, commands);
  AddStereoCommand(app, commands);
  AddRunCommand(app, commands);
  AddDemoCommand(app, commands);
  AddHarrisCommand(app, commands);
  AddHomographyCommand(app, commands);
  AddDetectCommand(app, commands);
  AddBenchCommand(app, commands);
#ifdef PARVIS_HAVE_CALIBRATE
  AddCalibrateCommand(app, commands);
#endif
  try {
    app.parse(argc, argv);
  } catch (const CLI::Success& e) {
    return app.exit(e);  // --help, --version
  } catch (const CLI::ParseError& e) {
    app.exit(e);  // prints the message (and usage) to stderr
    return kExitBadInput;
  }
  // Every exception ends here as exit 1 with a message, after the stack has unwound: the
  // destructors that put the cpufreq knob back and remove half-written files have run. (An
  // uncaught exception would call std::terminate without unwinding.)
  try {
    for (const Command& c : commands) {
      if (c.app->parsed()) return c.run();
    }
  } catch (const std::bad_alloc&) {
    std::cerr << "parvis: out of memory\n";
    return kExitRuntime;
  } catch (const std::exception& e) {
    std::cerr << "parvis: internal error: " << e.what() << "\n";
    return kExitRuntime;
  } catch (...) {
    std::cerr << "parvis: internal error: an unknown exception\n";
    return kExitRuntime;
  }
  std::cerr << "parvis: no command given (see --help)\n";
  return kExitBadInput;
}
