// A form generated from an OptionRegistry (io/options.h): one section per group ("build",
// "features", "stereo", ...), one row per entry with the widget its kind calls for (check box,
// spin box, text field, combo box), the entry's help and default as tooltip. There is no second
// list of option names: the rows are the registry's entries, in registration order.
#pragma once

#include <string>
#include <vector>

#include <QString>
#include <QWidget>

#include "io/options.h"

class QDoubleSpinBox;

namespace aerograsp {

// The tooltip of an entry: its help, the command-line option with its default and the range.
QString OptionToolTip(const OptionRegistry::Entry& entry);
// A spin box for a number entry of a registry outside a form (the Grasps tab's gripper and
// friction): range, default and tooltip are the entry's; a length in metres (a name ending in
// "_m") is shown in mm, with one decimal. OptionSpinBoxText reads it back as the registry's text.
QDoubleSpinBox* MakeOptionSpinBox(const OptionRegistry::Entry& entry, QWidget* parent);
// The value as OptionRegistry::SetFromText reads it (metres for a length).
std::string OptionSpinBoxText(const OptionRegistry::Entry& entry, const QDoubleSpinBox* box);
// 1000 for a length in metres shown in mm, else 1.
double OptionDisplayScale(const OptionRegistry::Entry& entry);

class OptionsForm : public QWidget {
 public:
  // `registry` must outlive the form.
  explicit OptionsForm(OptionRegistry* registry, QWidget* parent = nullptr);

  // Widgets -> registry targets (OptionRegistry::SetFromText). On a bad value returns false with
  // the registry's message (it names the option) and leaves the remaining entries unchanged.
  bool Apply(std::string* error);
  // Registry targets -> widgets.
  void Refresh();
  // JSON config files (OptionRegistry::SaveFile/LoadFile), through the widgets.
  bool SaveFile(const std::string& path, std::string* error);
  bool LoadFile(const std::string& path, std::string* error);

  // The widget of an entry (tests).
  QWidget* FieldWidget(const std::string& name) const;
  // Sets a field's text as a user would type it (tests).
  void SetFieldText(const std::string& name, const std::string& text);
  int num_rows() const { return static_cast<int>(fields_.size()); }

 private:
  std::string FieldText(size_t i) const;
  OptionRegistry* registry_;
  std::vector<QWidget*> fields_;  // One per registry entry, same order.
};

}  // namespace aerograsp
