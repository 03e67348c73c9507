// benches/povray/whitted_1980.pov
//
// POV-Ray 3.7 transcription of scenes/whitted_1980.toml (the classic picture of
// Turner Whitted's 1980 paper: a glass sphere in front of a mirror sphere, over
// a red and yellow checkerboard, under a blue sky). It exists only so that
// benches/whitted_vs_povray.sh can time POV-Ray on the same work as whitted;
// keep it in step with the TOML scene by hand. Render it with
//
//   povray +Ibenches/povray/whitted_1980.pov +O/tmp/pov.png +W1280 +H720 +Q9 -A +FN -D
//
// Every number below is taken from the TOML file; where POV-Ray's model differs
// from whitted's, the comment says how and why it was mapped the way it was.
//
// Switches (pass on the command line as  Declare=NAME=VALUE):
//   LEFT_HANDED=1    keep POV-Ray's native left-handed screen mapping (+x to the
//                    right of the picture) instead of matching whitted's
//                    right-handed camera (the default; see the camera below).
//   OPAQUE_SHADOWS=0 let the glass sphere cast POV-Ray's usual filtered
//                    (transparent) shadow instead of whitted's opaque one.
//   UV_CHECKER=0     colour the floor by the world-space rule, the parity of
//                    floor(x) + floor(y) + floor(z), instead of the default
//                    floor(x) + floor(-z) that whitted actually paints for
//                    this scene (see the checker material below).

#version 3.7;

#ifndef (LEFT_HANDED)    #declare LEFT_HANDED = 0;    #end
#ifndef (OPAQUE_SHADOWS) #declare OPAQUE_SHADOWS = 1; #end
#ifndef (UV_CHECKER)     #declare UV_CHECKER = 1;     #end

global_settings {
  // Colours are linear, as in whitted; no gamma correction inside the render.
  assumed_gamma 1.0

  // Recursion depth. whitted's [render].max_depth = 5 counts the bounces
  // (reflection or refraction rays) after the camera ray: camera ray = depth 0,
  // at most 5 secondary generations. POV-Ray's max_trace_level counts the
  // camera ray as level 1: Trace::TraceRay refuses a ray when the current level
  // is already >= max_trace_level, and the camera ray is traced at level 1, so
  // max_trace_level N allows the camera ray plus N-1 bounces. Hence 5 + 1 = 6.
  max_trace_level 6

  // [render].min_weight = 0.001: rays whose accumulated weight falls below
  // this are not traced (POV-Ray's default adc_bailout is 1/255).
  adc_bailout 0.001

  // [render].ambient = 0.12 multiplies each surface's diffuse colour. POV-Ray's
  // ambient term is pigment * finish.ambient * ambient_light, so every finish
  // below uses ambient 1 and the scene-wide level lives here.
  ambient_light rgb <0.12, 0.12, 0.12>
}

// --- Camera ------------------------------------------------------------------
// TOML: from (0, 1.6, -6), look_at (0, 0.9, 0), up +y, fov 38 = VERTICAL field
// of view in degrees. POV-Ray's `angle` is the HORIZONTAL field of view, across
// the `right` vector, so for a W x H image:
//   angle = 2 * atan(tan(vfov / 2) * W / H)      (~63.2 degrees at 16:9)
// and `right` has the image's aspect ratio as its length so pixels are square.
//
// Handedness: POV-Ray is left-handed (+x is to the right of the picture when
// looking down +z with +y up). whitted's scene is right-handed, so looking down
// +z from the camera, +x lies to the LEFT of the picture. POV-Ray's documented
// way to render a right-handed scene is a negative `right` vector
// (right -x*aspect): it mirrors the image about its vertical axis, while all
// coordinates stay exactly as in the TOML file.
#declare VFov   = 38.0;
#declare Aspect = image_width / image_height;
camera {
  perspective
  location <0.0, 1.6, -6.0>
  up    y
  #if (LEFT_HANDED)
    right  x * Aspect
  #else
    right -x * Aspect
  #end
  sky   y
  angle degrees(2 * atan(tan(radians(VFov / 2)) * Aspect))
  look_at <0.0, 0.9, 0.0>
}

// --- Background ----------------------------------------------------------------
// [render].background: the colour of rays that hit nothing.
background { color rgb <0.30, 0.50, 0.90> }

// --- Lights ----------------------------------------------------------------------
// Two point lights, no attenuation (POV-Ray: no fade_distance/fade_power given,
// so none), hard shadows (no area_light).
light_source { <-4.0, 7.0, -5.0> color rgb <0.75, 0.75, 0.75> }
light_source { < 5.0, 5.0, -3.0> color rgb <0.45, 0.45, 0.45> }

// --- Materials -----------------------------------------------------------------
// whitted's local model per light: diffuse * light * max(N.L, 0)
//   + specular * light * max(R.V, 0)^shininess, shadowed; plus ambient * diffuse.
// POV-Ray: `diffuse 1` (brilliance 1) times the pigment gives the first term;
// `phong k phong_size n` gives k * light * (R.V)^n, white (not `metallic`),
// which is the second term with specular = k (all our speculars are grey).

// materials.checker: checker texture of unit cubes in world space; the cell
// parity of floor(x)+floor(y)+floor(z) even -> `even`, evaluated at the hit
// point (y = 0 on the floor). POV-Ray's `checker` pattern is the same 3D
// unit-cube parity, the FIRST colour on even cells.
// But whitted-core's Texture::Checker treats a checker without
// `solid = true` (as in the TOML file) as squares in the plane's uv
// coordinates, and Plane's uv axes for normal +y are u = +x, v = -z, so it
// paints floor(x) + floor(-z): the opposite parity for non-integer z (every
// cell the other colour). The default UV_CHECKER=1 evaluates the pattern at
// (x, y, -z) to match the picture whitted renders (checked pixel by pixel:
// mean difference 0.2/255); UV_CHECKER=0 gives the world-space rule, which is
// what whitted renders if the scene's checker gets `solid = true`.
#declare M_Checker = texture {
  pigment { checker color rgb <0.95, 0.85, 0.10>,   // even
                    color rgb <0.85, 0.10, 0.08>    // odd
            #if (UV_CHECKER) scale <1, 1, -1> #end }
  finish  { ambient 1 diffuse 1 phong 0.1 phong_size 10 }
}

// materials.mirror: reflective 0.85 with fresnel = "none", i.e. a constant
// mirror weight: plain `reflection 0.85`, no fresnel keyword.
#declare M_Mirror = texture {
  pigment { color rgb <0.05, 0.05, 0.05> }
  finish  { ambient 1 diffuse 1 phong 0.8 phong_size 120
            reflection { 0.85 } }
}

// materials.glass: diffuse 0, specular 0.9 / shininess 200, reflective 1,
// transparent 0.95, ior "glass" = 1.5, under the global fresnel = "schlick":
// whitted weights the mirror ray by reflective * F and the refracted ray by
// transparent * (1 - F), F = Schlick's approximation.
// POV-Ray: `reflection { 0, 1 fresnel on }` weights the reflected ray by F
// (the exact dielectric Fresnel term; POV-Ray has no Schlick option, the two
// differ by at most a few percent at ior 1.5), `transmit 0.95` in the pigment
// gives the transmitted weight and `conserve_energy` scales it by (1 - F).
// ambient 0 / diffuse 0 because the diffuse colour is black; POV-Ray does not
// attenuate phong highlights by the transparency, nor does whitted.
#declare M_Glass = material {
  texture {
    pigment { color rgbt <1.0, 1.0, 1.0, 0.95> }
    finish  { ambient 0 diffuse 0 phong 0.9 phong_size 200
              reflection { 0.0, 1.0 fresnel on }
              conserve_energy }
  }
  interior { ior 1.5 }
}

// --- Objects ---------------------------------------------------------------------
// Plane through (0,0,0) with normal +y.
plane { y, 0 texture { M_Checker } }

sphere { <-1.0, 1.1,  1.2>, 1.1 texture { M_Mirror } }

#if (OPAQUE_SHADOWS)
  // whitted's shadows are opaque: any object between a point and a light
  // blocks it, glass included. POV-Ray filters shadow rays through transparent
  // objects instead, so the glass sphere itself casts no shadow and an
  // invisible opaque twin, seen only by shadow rays (no_image: not by camera
  // or refracted rays; no_reflection: not by reflected rays), casts it. The
  // twin is a hair smaller so that it never competes with the glass surface.
  sphere { <0.75, 0.9, -1.2>, 0.9 material { M_Glass } no_shadow }
  sphere { <0.75, 0.9, -1.2>, 0.9 - 1e-4
           pigment { color rgb 0 } no_image no_reflection no_radiosity }
#else
  sphere { <0.75, 0.9, -1.2>, 0.9 material { M_Glass } }
#end
