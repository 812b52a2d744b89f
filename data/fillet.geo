// An airfoil-root-to-platform section: the platform (bottom), the airfoil wall rising from it
// through a concave fillet, and a cooling hole in the root. A realistic 2D area that is hard
// to quad-mesh well: a tight fillet next to long straight edges, a curved wall, and a small
// hole. Meshes in about 20 ms with Gmsh's defaults. Also the bundled demo geometry.
lc = 0.1;    // nominal element size (the job's S)
lh = 0.05;   // finer around the cooling hole

Point(1) = {0.0, 0.0, 0, lc};
Point(2) = {3.0, 0.0, 0, lc};
Point(3) = {3.0, 0.4, 0, lc};
Point(4) = {1.2, 0.4, 0, lc};   // platform meets the fillet
Point(5) = {1.2, 0.7, 0};       // fillet centre (radius 0.3)
Point(6) = {0.9, 0.7, 0, lc};   // fillet meets the airfoil wall
Point(7) = {0.82, 1.3, 0, lc};
Point(8) = {0.72, 2.0, 0, lc};
Point(9) = {0.0, 2.0, 0, lc};

Line(1) = {1, 2};
Line(2) = {2, 3};
Line(3) = {3, 4};
Circle(4) = {4, 5, 6};
Spline(5) = {6, 7, 8};
Line(6) = {8, 9};
Line(7) = {9, 1};

Point(10) = {0.40, 0.80, 0};     // cooling hole centre
Point(11) = {0.52, 0.80, 0, lh};
Point(12) = {0.28, 0.80, 0, lh};
Circle(8) = {11, 10, 12};
Circle(9) = {12, 10, 11};

Curve Loop(1) = {1, 2, 3, 4, 5, 6, 7};
Curve Loop(2) = {8, 9};
Plane Surface(1) = {1, 2};

Physical Surface("section", 1) = {1};
Physical Curve("platform", 2) = {3};
Physical Curve("fillet", 3) = {4};
Physical Curve("wall", 4) = {5};
Physical Curve("hole", 5) = {8, 9};
