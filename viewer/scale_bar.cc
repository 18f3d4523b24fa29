#include "viewer/scale_bar.h"

#include <cmath>
#include <cstdio>

#include <vtkActor2D.h>
#include <vtkCallbackCommand.h>
#include <vtkCamera.h>
#include <vtkCellArray.h>
#include <vtkPoints.h>
#include <vtkPolyData.h>
#include <vtkPolyDataMapper2D.h>
#include <vtkProperty2D.h>
#include <vtkRenderer.h>
#include <vtkTextActor.h>
#include <vtkTextProperty.h>

namespace aerograsp {
namespace {

constexpr double kTargetPixels = 140;  // The bar is at most this long, at least 40 % of it.
constexpr double kMarginPixels = 24;

}  // namespace

ScaleBar::ScaleBar() {
  points_ = vtkSmartPointer<vtkPoints>::New();
  points_->SetNumberOfPoints(6);
  auto lines = vtkSmartPointer<vtkCellArray>::New();
  const vtkIdType bar[2] = {0, 1}, left[2] = {2, 3}, right[2] = {4, 5};
  lines->InsertNextCell(2, bar);
  lines->InsertNextCell(2, left);
  lines->InsertNextCell(2, right);
  auto data = vtkSmartPointer<vtkPolyData>::New();
  data->SetPoints(points_);
  data->SetLines(lines);
  auto mapper = vtkSmartPointer<vtkPolyDataMapper2D>::New();
  mapper->SetInputData(data);
  bar_ = vtkSmartPointer<vtkActor2D>::New();
  bar_->SetMapper(mapper);
  bar_->GetProperty()->SetColor(1, 1, 1);
  bar_->GetProperty()->SetLineWidth(3);
  bar_->PickableOff();
  text_ = vtkSmartPointer<vtkTextActor>::New();
  text_->GetTextProperty()->SetFontSize(18);
  text_->GetTextProperty()->SetColor(1, 1, 1);
  text_->GetTextProperty()->BoldOn();
  text_->GetTextProperty()->ShadowOn();
  text_->PickableOff();
  observer_ = vtkSmartPointer<vtkCallbackCommand>::New();
  observer_->SetClientData(this);
  observer_->SetCallback(
      [](vtkObject*, unsigned long, void* self, void*) { static_cast<ScaleBar*>(self)->Update(); });
}

ScaleBar::~ScaleBar() {
  if (renderer_) renderer_->RemoveObserver(observer_tag_);
}

void ScaleBar::Attach(vtkRenderer* renderer) {
  if (renderer_ != renderer) {
    if (renderer_) renderer_->RemoveObserver(observer_tag_);
    renderer_ = renderer;
    observer_tag_ = renderer_->AddObserver(vtkCommand::StartEvent, observer_);
  }
  if (!renderer_->HasViewProp(bar_)) renderer_->AddViewProp(bar_);
  if (!renderer_->HasViewProp(text_)) renderer_->AddViewProp(text_);
  Update();
}

double ScaleBar::RoundDown(double metres) {
  if (!(metres > 0)) return 0;
  const double power = std::pow(10.0, std::floor(std::log10(metres)));
  for (double step : {5.0, 2.0, 1.0}) {
    if (step * power <= metres * (1 + 1e-9)) return step * power;
  }
  return power;
}

std::string ScaleBar::Label(double metres) {
  char buf[32];
  if (metres >= 1.0) {
    std::snprintf(buf, sizeof(buf), "%g m", metres);
  } else {
    std::snprintf(buf, sizeof(buf), "%g mm", std::round(metres * 1e6) / 1e3);
  }
  return buf;
}

void ScaleBar::Update() {
  if (!renderer_) return;
  const int* size = renderer_->GetSize();
  vtkCamera* camera = renderer_->GetActiveCamera();
  if (!camera || size[0] <= 0 || size[1] <= 0) return;
  // Metres per pixel at the focal point's depth.
  const double height_m =
      camera->GetParallelProjection()
          ? 2 * camera->GetParallelScale()
          : 2 * camera->GetDistance() * std::tan(0.5 * camera->GetViewAngle() * M_PI / 180.0);
  const double metres_per_pixel = height_m / size[1];
  metres_ = RoundDown(kTargetPixels * metres_per_pixel);
  pixels_ = metres_ > 0 ? metres_ / metres_per_pixel : 0;
  label_ = Label(metres_);
  const double x0 = kMarginPixels, x1 = x0 + pixels_, y = kMarginPixels, tick = 7;
  points_->SetPoint(0, x0, y, 0);
  points_->SetPoint(1, x1, y, 0);
  points_->SetPoint(2, x0, y - tick, 0);
  points_->SetPoint(3, x0, y + tick, 0);
  points_->SetPoint(4, x1, y - tick, 0);
  points_->SetPoint(5, x1, y + tick, 0);
  points_->Modified();
  text_->SetInput((note_.empty() ? label_ : label_ + "   (" + note_ + ")").c_str());
  text_->SetPosition(x1 + 10, y - 9);
}

}  // namespace aerograsp
