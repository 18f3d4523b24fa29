// The unit convention of every input and output.
//
// - Values are SI: lengths in metres, angles in the unit their name ends in (`_deg`), pixels in
//   `_px`. Every option, JSON key and table column names its unit (`gripper.max_opening_m`,
//   `centre_error_mm`, `baseline_m`); human text prints the unit after every number.
// - A length typed by the user (an option whose name ends in `_m`, a `--position`, a
//   `--gripper-width`) may carry its unit: `120mm`, `12cm`, `0.12m` (a space before the unit is
//   allowed). A bare number is in metres. So `--gripper-width 120` is 120 m, which every length
//   option's range refuses, with a hint to write `120mm`.
#pragma once

#include <string>
#include <vector>

namespace aerograsp {

// Metres from "0.12", "120mm", "12 cm", "0.12m", "-3e-2 m". Throws UsageError naming `what`
// ("option gripper.max_opening_m", "--position") when the text is no length.
double ParseLengthM(const std::string& text, const std::string& what);

// Comma-separated lengths ("0,0,75mm" or "0.01m,0,75mm"): a unit after the last value applies to
// every value without its own. Throws UsageError naming `what` when a value is no length or the
// count is not one of `counts`.
std::vector<double> ParseLengthsM(const std::string& text, const std::string& what,
                                  const std::vector<int>& counts);

// Whether a registry option holds a length in metres (its name ends in "_m").
bool IsLengthName(const std::string& name);

// "120 mm" / "1.5 mm" (millimetres, one decimal), for human text.
std::string FormatMm(double metres);

}  // namespace aerograsp
