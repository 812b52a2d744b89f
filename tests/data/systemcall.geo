// Must be refused before Gmsh runs it: the test checks that the marker file never appears.
Point(1) = {0, 0, 0};
SystemCall StrCat("touch ", "MARKER");
