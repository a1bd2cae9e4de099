"""Geometry a turtle makes: numpy arrays ready for drawing, meshes of the primitives, OBJ export.

:class:`Geometry` holds line segments, cylinder instances and primitive instances (with transforms
and colours) plus the turtle's path; a view draws hundreds of thousands of segments from these
arrays without Python loops. :func:`lsys_studio.export.obj.write_obj` saves it for other 3D programs.
"""

from lsys_studio.geometry.arrays import PRIMITIVE_KINDS, Cylinders, Geometry, Lines, Primitives, TurtlePath
from lsys_studio.geometry.meshes import Mesh, cylinder_mesh, primitive_mesh, sides

__all__ = ["Geometry", "Lines", "Cylinders", "Primitives", "TurtlePath", "PRIMITIVE_KINDS",
           "Mesh", "cylinder_mesh", "primitive_mesh", "sides",]
