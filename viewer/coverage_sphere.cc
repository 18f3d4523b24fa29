#include "viewer/coverage_sphere.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <string>

#include <vtkCellArray.h>
#include <vtkCellData.h>
#include <vtkDoubleArray.h>
#include <vtkFloatArray.h>
#include <vtkIntArray.h>
#include <vtkLookupTable.h>
#include <vtkPointData.h>
#include <vtkPoints.h>
#include <vtkPolyData.h>
#include <vtkStringArray.h>

namespace aerograsp {
namespace {

constexpr int kAz = BuildQuality::kAzimuthBins;
constexpr int kEl = BuildQuality::kElevationBins;
constexpr double kDeg = M_PI / 180.0;

// Unit direction of azimuth / elevation (radians), the inverse of quality.cc's atan2 / asin.
Eigen::Vector3d Direction(double azimuth, double elevation) {
  return {std::cos(elevation) * std::cos(azimuth), std::cos(elevation) * std::sin(azimuth),
          std::sin(elevation)};
}

double AzimuthOfBin(double a) { return -M_PI + a * 2 * M_PI / kAz; }
double ElevationOfRow(double e) { return -M_PI / 2 + e * M_PI / kEl; }

bool HasGrid(const BuildQuality& q) {
  const size_t n = static_cast<size_t>(kAz * kEl);
  return q.views_per_cell.size() == n && q.points_per_cell.size() == n;
}

}  // namespace

CoverageFrame CoverageFrameOf(const Model& model) {
  CoverageFrame f;
  f.centre = 0.5 * (model.bbox_min_in_object + model.bbox_max_in_object);
  const double half_diagonal = 0.5 * (model.bbox_max_in_object - model.bbox_min_in_object).norm();
  f.radius = kCoverageRadiusFactor * std::max(0.01, half_diagonal);
  return f;
}

vtkSmartPointer<vtkPolyData> BuildCoverageSphere(const BuildQuality& quality,
                                                 const CoverageFrame& frame, int segments) {
  segments = std::max(1, segments);
  const bool grid = HasGrid(quality);
  auto points = vtkSmartPointer<vtkPoints>::New();
  auto normals = vtkSmartPointer<vtkFloatArray>::New();
  normals->SetNumberOfComponents(3);
  normals->SetName("Normals");
  auto polys = vtkSmartPointer<vtkCellArray>::New();
  auto scalars = vtkSmartPointer<vtkDoubleArray>::New();
  scalars->SetName("points");
  auto views = vtkSmartPointer<vtkIntArray>::New();
  views->SetName("views");
  auto cells = vtkSmartPointer<vtkIntArray>::New();
  cells->SetName("cell");

  for (int e = 0; e < kEl; ++e) {
    for (int a = 0; a < kAz; ++a) {
      const int cell = e * kAz + a;
      const int n_views = grid ? quality.views_per_cell[static_cast<size_t>(cell)] : 0;
      const double value = n_views > 0 ? quality.points_per_cell[static_cast<size_t>(cell)]
                                       : std::numeric_limits<double>::quiet_NaN();
      // The patch's own (segments + 1)^2 grid of points, so every cell is flat-coloured.
      const vtkIdType first = points->GetNumberOfPoints();
      for (int j = 0; j <= segments; ++j) {
        for (int i = 0; i <= segments; ++i) {
          const Eigen::Vector3d d = Direction(AzimuthOfBin(a + double(i) / segments),
                                              ElevationOfRow(e + double(j) / segments));
          const Eigen::Vector3d p = frame.centre + frame.radius * d;
          points->InsertNextPoint(p.data());
          normals->InsertNextTuple3(d.x(), d.y(), d.z());
        }
      }
      auto id = [&](int i, int j) { return first + j * (segments + 1) + i; };
      for (int j = 0; j < segments; ++j) {
        for (int i = 0; i < segments; ++i) {
          // Counter-clockwise from outside: east along the bottom edge, then up.
          const bool south_pole = e == 0 && j == 0;
          const bool north_pole = e == kEl - 1 && j == segments - 1;
          if (south_pole) {
            const vtkIdType tri[3] = {id(i, 0), id(i + 1, 1), id(i, 1)};
            polys->InsertNextCell(3, tri);
          } else if (north_pole) {
            const vtkIdType tri[3] = {id(i, j), id(i + 1, j), id(i, j + 1)};
            polys->InsertNextCell(3, tri);
          } else {
            const vtkIdType quad[4] = {id(i, j), id(i + 1, j), id(i + 1, j + 1), id(i, j + 1)};
            polys->InsertNextCell(4, quad);
          }
          scalars->InsertNextValue(value);
          views->InsertNextValue(n_views);
          cells->InsertNextValue(cell);
        }
      }
    }
  }
  auto data = vtkSmartPointer<vtkPolyData>::New();
  data->SetPoints(points);
  data->SetPolys(polys);
  data->GetPointData()->SetNormals(normals);
  data->GetCellData()->SetScalars(scalars);
  data->GetCellData()->AddArray(views);
  data->GetCellData()->AddArray(cells);
  return data;
}

vtkSmartPointer<vtkPolyData> BuildCoverageGrid(const CoverageFrame& frame, int segments) {
  segments = std::max(1, segments);
  const double r = 1.003 * frame.radius;
  auto points = vtkSmartPointer<vtkPoints>::New();
  auto lines = vtkSmartPointer<vtkCellArray>::New();
  auto polyline = [&](const std::vector<Eigen::Vector3d>& dirs) {
    lines->InsertNextCell(static_cast<int>(dirs.size()));
    for (const Eigen::Vector3d& d : dirs) {
      const Eigen::Vector3d p = frame.centre + r * d;
      lines->InsertCellPoint(points->InsertNextPoint(p.data()));
    }
  };
  for (int a = 0; a < kAz; ++a) {  // Meridians, pole to pole.
    std::vector<Eigen::Vector3d> dirs;
    for (int k = 0; k <= kEl * segments; ++k)
      dirs.push_back(Direction(AzimuthOfBin(a), ElevationOfRow(double(k) / segments)));
    polyline(dirs);
  }
  for (int e = 1; e < kEl; ++e) {  // Parallels, closed rings.
    std::vector<Eigen::Vector3d> dirs;
    for (int k = 0; k <= kAz * segments; ++k)
      dirs.push_back(Direction(AzimuthOfBin(double(k) / segments), ElevationOfRow(e)));
    polyline(dirs);
  }
  auto data = vtkSmartPointer<vtkPolyData>::New();
  data->SetPoints(points);
  data->SetLines(lines);
  return data;
}

vtkSmartPointer<vtkPolyData> BuildCoverageViewMarkers(const Model& model,
                                                      const CoverageFrame& frame) {
  auto points = vtkSmartPointer<vtkPoints>::New();
  auto verts = vtkSmartPointer<vtkCellArray>::New();
  for (const ModelingView& v : model.views) {
    const Eigen::Matrix3d R = v.left_rect_from_object.topLeftCorner<3, 3>();
    const Eigen::Vector3d camera = -R.transpose() * v.left_rect_from_object.topRightCorner<3, 1>();
    const Eigen::Vector3d d = camera - frame.centre;
    if (d.norm() < 1e-9) continue;
    const Eigen::Vector3d p = frame.centre + frame.radius * d.normalized();
    const vtkIdType id = points->InsertNextPoint(p.data());
    verts->InsertNextCell(1, &id);
  }
  auto data = vtkSmartPointer<vtkPolyData>::New();
  data->SetPoints(points);
  data->SetVerts(verts);
  return data;
}

vtkSmartPointer<vtkPolyData> BuildCoverageLabels(const BuildQuality& quality,
                                                 const CoverageFrame& frame) {
  auto points = vtkSmartPointer<vtkPoints>::New();
  auto verts = vtkSmartPointer<vtkCellArray>::New();
  auto labels = vtkSmartPointer<vtkStringArray>::New();
  labels->SetName("label");
  if (HasGrid(quality)) {
    for (int e = 0; e < kEl; ++e) {
      for (int a = 0; a < kAz; ++a) {
        const size_t cell = static_cast<size_t>(e * kAz + a);
        if (quality.views_per_cell[cell] <= 0) continue;
        // The polar cells' centres sit nearer the pole than their middle elevation.
        const double el = e == 0 ? -75 * kDeg : e == kEl - 1 ? 75 * kDeg : ElevationOfRow(e + 0.5);
        const Eigen::Vector3d p =
            frame.centre + 1.02 * frame.radius * Direction(AzimuthOfBin(a + 0.5), el);
        const vtkIdType id = points->InsertNextPoint(p.data());
        verts->InsertNextCell(1, &id);
        labels->InsertNextValue(std::to_string(quality.points_per_cell[cell]));
      }
    }
  }
  auto data = vtkSmartPointer<vtkPolyData>::New();
  data->SetPoints(points);
  data->SetVerts(verts);
  data->GetPointData()->AddArray(labels);
  return data;
}

vtkSmartPointer<vtkLookupTable> CoverageLookupTable(const BuildQuality& quality, double opacity) {
  int max_points = 1;
  if (HasGrid(quality)) {
    for (size_t c = 0; c < quality.points_per_cell.size(); ++c) {
      if (quality.views_per_cell[c] > 0)
        max_points = std::max(max_points, quality.points_per_cell[c]);
    }
  }
  // Blue -> teal -> yellow-green -> amber, bright enough to read on the dark background.
  const double stops[4][3] = {
      {0.25, 0.35, 0.95}, {0.10, 0.70, 0.75}, {0.60, 0.85, 0.25}, {1.00, 0.75, 0.10}};
  constexpr int kColors = 256;
  auto lut = vtkSmartPointer<vtkLookupTable>::New();
  lut->SetNumberOfTableValues(kColors);
  lut->SetTableRange(0, max_points);
  for (int k = 0; k < kColors; ++k) {
    const double t = 3.0 * k / (kColors - 1);
    const int s = std::min(2, static_cast<int>(t));
    const double f = t - s;
    lut->SetTableValue(k, (1 - f) * stops[s][0] + f * stops[s + 1][0],
                       (1 - f) * stops[s][1] + f * stops[s + 1][1],
                       (1 - f) * stops[s][2] + f * stops[s + 1][2], opacity);
  }
  // No view: a faint grey on the sphere, a solid one in the legend.
  lut->SetNanColor(0.55, 0.56, 0.60, opacity < 1 ? 0.3 * opacity : 1.0);
  return lut;
}

}  // namespace aerograsp
