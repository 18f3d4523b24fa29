// Progress (io/progress.h) forwarded to Qt: the library calls it from a worker thread, the
// signals reach the studio's widgets through queued connections in the GUI thread.
#pragma once

#include <QObject>
#include <QString>

#include "io/progress.h"

namespace aerograsp {

class QtProgress : public QObject, public Progress {
  Q_OBJECT

 public:
  explicit QtProgress(QObject* parent = nullptr) : QObject(parent) {}
  void BeginStage(const std::string& stage, size_t total) override {
    emit stageBegun(QString::fromStdString(stage), static_cast<qulonglong>(total));
  }
  void Advance(size_t done) override { emit advanced(static_cast<qulonglong>(done)); }
  void Message(const std::string& text) override { emit message(QString::fromStdString(text)); }

 signals:
  void stageBegun(const QString& stage, qulonglong total);
  void advanced(qulonglong done);
  void message(const QString& text);
};

}  // namespace aerograsp
