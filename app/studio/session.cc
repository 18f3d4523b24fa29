#include "app/studio/session.h"

#include <QDir>
#include <QFile>
#include <QMenu>
#include <QSettings>
#include <QStandardPaths>

#include "app/studio/studio_common.h"
#include "io/atomic_file.h"
#include "io/model_io.h"

namespace aerograsp {

Session::Session(const QString& autosave_path, const QString& settings_organization,
                 const QString& settings_application, QObject* parent)
    : QObject(parent),
      autosave_path_(autosave_path),
      organization_(settings_organization),
      application_(settings_application) {}

QString Session::autosave_path() const {
  if (!autosave_path_.isEmpty()) return autosave_path_;
  const QString dir = QStandardPaths::writableLocation(QStandardPaths::AppLocalDataLocation);
  QDir().mkpath(dir);
  return dir + "/autosave.agm";
}

bool Session::has_autosave() const { return QFile::exists(autosave_path()); }

QString Session::autosave_source() const {
  QFile source(autosave_path() + ".source");
  if (!source.open(QIODevice::ReadOnly)) return QString();
  return QString::fromUtf8(source.readAll());
}

bool Session::WriteAutosave(const Model& model, const QString& source, QString* error) const {
  return CatchInto(error, [&] {
    WriteModel(model, autosave_path().toStdString());
    WriteFileAtomic((autosave_path() + ".source").toStdString(), source.toStdString());
  });
}

void Session::ClearAutosave() const {
  QFile::remove(autosave_path());
  QFile::remove(autosave_path() + ".source");
}

QStringList Session::recent_files() const {
  QSettings settings(organization_, application_);
  return settings.value("recent").toStringList();
}

void Session::AddRecent(const QString& path) {
  QSettings settings(organization_, application_);
  QStringList recent = settings.value("recent").toStringList();
  recent.removeAll(path);
  recent.prepend(path);
  while (recent.size() > 10) recent.removeLast();
  settings.setValue("recent", recent);
  RefreshRecentMenu();
}

void Session::RemoveRecent(const QString& path) {
  QSettings settings(organization_, application_);
  QStringList recent = settings.value("recent").toStringList();
  recent.removeAll(path);
  settings.setValue("recent", recent);
  RefreshRecentMenu();
}

void Session::SetRecentMenu(QMenu* menu, std::function<void(const QString&)> open) {
  recent_menu_ = menu;
  open_ = std::move(open);
  RefreshRecentMenu();
}

void Session::RefreshRecentMenu() {
  if (!recent_menu_) return;
  recent_menu_->clear();
  for (const QString& path : recent_files()) {
    recent_menu_->addAction(path, recent_menu_, [this, path] {
      if (open_) open_(path);
    });
  }
}

}  // namespace aerograsp
