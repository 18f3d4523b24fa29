// A scale bar for a 3D view: a horizontal bar in the lower left corner whose length on screen is
// a round distance at the depth of the camera's focal point (1, 2 or 5 times a power of ten, in
// mm), with its label ("50 mm"). It follows zoom and window size: it is recomputed before every
// render of the renderer it is attached to.
#pragma once

#include <string>

#include <vtkSmartPointer.h>

class vtkActor2D;
class vtkCallbackCommand;
class vtkPoints;
class vtkRenderer;
class vtkTextActor;

namespace aerograsp {

class ScaleBar {
 public:
  ScaleBar();
  ~ScaleBar();
  ScaleBar(const ScaleBar&) = delete;
  ScaleBar& operator=(const ScaleBar&) = delete;

  // Adds the bar to `renderer` (again after the renderer's props were removed) and keeps it
  // up to date on each of its renders.
  void Attach(vtkRenderer* renderer);
  // Recomputes the bar for the renderer's current camera and size.
  void Update();

  // Text after the label ("grid 20 mm"), "" for none.
  void SetNote(const std::string& note) { note_ = note; }

  // What is drawn now: the distance the bar stands for, its length in pixels, its label.
  double metres() const { return metres_; }
  double pixels() const { return pixels_; }
  const std::string& label() const { return label_; }

  // The round distance (1, 2 or 5 x 10^k m) nearest below `metres`, and its label in mm (or m
  // from 1 m on).
  static double RoundDown(double metres);
  static std::string Label(double metres);

 private:
  vtkRenderer* renderer_ = nullptr;
  vtkSmartPointer<vtkPoints> points_;
  vtkSmartPointer<vtkActor2D> bar_;
  vtkSmartPointer<vtkTextActor> text_;
  vtkSmartPointer<vtkCallbackCommand> observer_;
  unsigned long observer_tag_ = 0;
  double metres_ = 0, pixels_ = 0;
  std::string label_, note_;
};

}  // namespace aerograsp
