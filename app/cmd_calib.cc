#include "app/command.h"
#include "io/error.h"

namespace aerograsp {

void RegisterCalibCommand(CLI::App& app, RunFunction* run) {
  app.add_subcommand("calib", "(not yet implemented)")->callback([run] {
    *run = [](CommandContext&) -> int { throw Error("calib is not implemented yet"); };
  });
}

}  // namespace aerograsp
