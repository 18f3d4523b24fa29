# VTK scene code (added by the studio work).
