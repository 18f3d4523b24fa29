// What the studio keeps between sessions besides the model files: the autosave of unsaved edits
// and the recent files.
//
// Autosave: after every edit the open model is written to autosave_path() (the platform's app
// data folder unless a path is given) and the file it came from to "<autosave>.source"; saving
// or closing the window cleanly removes both, so an autosave found at the next start means the
// studio ended without saving (StudioWindow offers it back). Recent files: the ten files and
// folders opened last, most recent first, in QSettings under the given organization and
// application (tests use their own scope, never the user's).
#pragma once

#include <functional>

#include <QObject>
#include <QString>
#include <QStringList>

#include "io/model.h"

class QMenu;

namespace aerograsp {

class Session : public QObject {
 public:
  // `autosave_path` empty = the app data folder.
  Session(const QString& autosave_path, const QString& settings_organization,
          const QString& settings_application, QObject* parent = nullptr);

  QString autosave_path() const;
  bool has_autosave() const;
  // The file the autosaved model came from (empty: a model never saved).
  QString autosave_source() const;
  // Writes `model` and its `source` file name; false with the message in *error.
  bool WriteAutosave(const Model& model, const QString& source, QString* error) const;
  void ClearAutosave() const;

  QStringList recent_files() const;
  void AddRecent(const QString& path);
  void RemoveRecent(const QString& path);
  // The menu that lists the recent files (refilled after every change); choosing one calls `open`.
  void SetRecentMenu(QMenu* menu, std::function<void(const QString&)> open);

 private:
  void RefreshRecentMenu();

  QString autosave_path_;
  QString organization_, application_;
  QMenu* recent_menu_ = nullptr;
  std::function<void(const QString&)> open_;
};

}  // namespace aerograsp
