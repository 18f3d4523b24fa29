#include "app/studio/options_form.h"

#include <cmath>

#include <QCheckBox>
#include <QComboBox>
#include <QDoubleSpinBox>
#include <QFormLayout>
#include <QGroupBox>
#include <QLineEdit>
#include <QSpinBox>
#include <QVBoxLayout>

#include "io/error.h"

namespace aerograsp {

QString OptionToolTip(const OptionRegistry::Entry& e) {
  QString tip = QString::fromStdString(e.help + "\n--" + e.name + " (default " +
                                       (e.default_text.empty() ? "empty" : e.default_text) + ")");
  if (std::isfinite(e.min) || std::isfinite(e.max)) {
    tip += QString(", range [%1, %2]").arg(e.min).arg(e.max);
  }
  return tip;
}

double OptionDisplayScale(const OptionRegistry::Entry& e) {
  const std::string& n = e.name;
  const bool metres = n.size() > 2 && n.compare(n.size() - 2, 2, "_m") == 0;
  return metres ? 1000.0 : 1.0;
}

QDoubleSpinBox* MakeOptionSpinBox(const OptionRegistry::Entry& e, QWidget* parent) {
  auto* box = new QDoubleSpinBox(parent);
  const double scale = OptionDisplayScale(e);
  box->setDecimals(scale == 1000.0 ? 1 : 2);
  box->setRange(std::isfinite(e.min) ? scale * e.min : -1e9,
                std::isfinite(e.max) ? scale * e.max : 1e9);
  box->setSingleStep(scale == 1000.0 ? 1.0 : 0.05);
  if (scale == 1000.0) box->setSuffix(" mm");
  box->setValue(scale * std::stod(OptionRegistry::ValueText(e)));
  box->setToolTip(OptionToolTip(e));
  box->setObjectName(QString::fromStdString(e.name));
  return box;
}

std::string OptionSpinBoxText(const OptionRegistry::Entry& e, const QDoubleSpinBox* box) {
  return QString::number(box->value() / OptionDisplayScale(e), 'g', 12).toStdString();
}

OptionsForm::OptionsForm(OptionRegistry* registry, QWidget* parent)
    : QWidget(parent), registry_(registry) {
  auto* layout = new QVBoxLayout(this);
  QFormLayout* form = nullptr;
  std::string group = "\x01";
  for (const OptionRegistry::Entry& e : registry_->entries()) {
    if (e.group() != group) {
      group = e.group();
      auto* box = new QGroupBox(QString::fromStdString(group), this);
      form = new QFormLayout(box);
      form->setFieldGrowthPolicy(QFormLayout::AllNonFixedFieldsGrow);
      layout->addWidget(box);
    }
    QWidget* field = nullptr;
    switch (e.kind) {
      case OptionRegistry::Kind::kBool:
        field = new QCheckBox(this);
        break;
      case OptionRegistry::Kind::kInt: {
        auto* spin = new QSpinBox(this);
        spin->setRange(std::isfinite(e.min) ? static_cast<int>(e.min) : -1000000000,
                       std::isfinite(e.max) ? static_cast<int>(e.max) : 1000000000);
        field = spin;
        break;
      }
      case OptionRegistry::Kind::kChoice: {
        auto* combo = new QComboBox(this);
        for (const std::string& c : e.choices) combo->addItem(QString::fromStdString(c));
        field = combo;
        break;
      }
      case OptionRegistry::Kind::kDouble:
      case OptionRegistry::Kind::kString:
        field = new QLineEdit(this);
        break;
    }
    field->setToolTip(OptionToolTip(e));
    field->setObjectName(QString::fromStdString(e.name));
    form->addRow(QString::fromStdString(e.field()), field);
    fields_.push_back(field);
  }
  layout->addStretch(1);
  Refresh();
}

std::string OptionsForm::FieldText(size_t i) const {
  QWidget* w = fields_[i];
  if (auto* check = qobject_cast<QCheckBox*>(w)) return check->isChecked() ? "true" : "false";
  if (auto* spin = qobject_cast<QSpinBox*>(w)) return std::to_string(spin->value());
  if (auto* combo = qobject_cast<QComboBox*>(w)) return combo->currentText().toStdString();
  return static_cast<QLineEdit*>(w)->text().trimmed().toStdString();
}

bool OptionsForm::Apply(std::string* error) {
  const auto& entries = registry_->entries();
  for (size_t i = 0; i < entries.size(); ++i) {
    try {
      OptionRegistry::SetFromText(entries[i], FieldText(i));
    } catch (const std::exception& e) {
      if (error) *error = e.what();
      fields_[i]->setFocus();
      return false;
    }
  }
  return true;
}

void OptionsForm::Refresh() {
  const auto& entries = registry_->entries();
  for (size_t i = 0; i < entries.size(); ++i) {
    const QString text = QString::fromStdString(OptionRegistry::ValueText(entries[i]));
    QWidget* w = fields_[i];
    if (auto* check = qobject_cast<QCheckBox*>(w)) {
      check->setChecked(text == "true");
    } else if (auto* spin = qobject_cast<QSpinBox*>(w)) {
      spin->setValue(text.toInt());
    } else if (auto* combo = qobject_cast<QComboBox*>(w)) {
      combo->setCurrentText(text);
    } else {
      static_cast<QLineEdit*>(w)->setText(text);
    }
  }
}

bool OptionsForm::SaveFile(const std::string& path, std::string* error) {
  if (!Apply(error)) return false;
  try {
    registry_->SaveFile(path);
  } catch (const std::exception& e) {
    if (error) *error = e.what();
    return false;
  }
  return true;
}

bool OptionsForm::LoadFile(const std::string& path, std::string* error) {
  try {
    registry_->LoadFile(path);
  } catch (const std::exception& e) {
    if (error) *error = e.what();
    Refresh();
    return false;
  }
  Refresh();
  return true;
}

QWidget* OptionsForm::FieldWidget(const std::string& name) const {
  const auto& entries = registry_->entries();
  for (size_t i = 0; i < entries.size(); ++i) {
    if (entries[i].name == name) return fields_[i];
  }
  return nullptr;
}

void OptionsForm::SetFieldText(const std::string& name, const std::string& text) {
  QWidget* w = FieldWidget(name);
  if (!w) return;
  const QString t = QString::fromStdString(text);
  if (auto* check = qobject_cast<QCheckBox*>(w)) {
    check->setChecked(t == "true");
  } else if (auto* spin = qobject_cast<QSpinBox*>(w)) {
    spin->setValue(t.toInt());
  } else if (auto* combo = qobject_cast<QComboBox*>(w)) {
    combo->setCurrentText(t);
  } else {
    static_cast<QLineEdit*>(w)->setText(t);
  }
}

}  // namespace aerograsp
