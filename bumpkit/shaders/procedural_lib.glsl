// The course's four object-space procedural textures ("textures procédurales", examples 1-4),
// transcribed with their constants. V is the object-space position; each pattern normalises it.
// bumpkit/procedural.py is the numpy twin: keep the two in step (the tests compare them).
// procedural_color(V) picks the pattern named by PATTERN (1 bands, 2 checker, 3 beach ball, 4 star).

// Example 1 and 2
const vec3 onColor = vec3(1.0, 1.0, 1.0);
const vec3 offColor = vec3(0.0, 0.0, 0.0);
const int numSquaresPerSide = 8;

vec3 pattern_bands(vec3 V) {
    vec3 NV = normalize(V);
    // Map -1,1 to 0,numSquaresPerSide
    float onOrOff = ((NV.z + 1.0) * float(numSquaresPerSide)) / 2.0;
    // mod 2 >= 1
    onOrOff = step(1.0, mod(onOrOff, 2.0));
    return mix(offColor, onColor, onOrOff);
}

vec3 pattern_checker(vec3 V) {
    vec3 NV = normalize(V);
    vec3 onOrOff = ((NV + 1.0) * float(numSquaresPerSide)) / 2.0;
    onOrOff = step(1.0, mod(onOrOff, 2.0));
    // 3-way xor
    onOrOff.x = step(0.5, mod(onOrOff.x + onOrOff.y + onOrOff.z, 2.0));
    return mix(offColor, onColor, onOrOff.x);
}

// Example 3: beach ball
const vec3 myRed = vec3(1.0, 0.0, 0.0);
const vec3 myGreen = vec3(0.0, 1.0, 0.0);
const vec3 myBlue = vec3(0.0, 0.0, 1.0);
const vec3 myWhite = vec3(1.0, 1.0, 1.0);
const vec3 myBlack = vec3(0.0, 0.0, 0.0);
const vec3 northHalfSpace = vec3(0.0, 0.0, 1.0);
const vec3 northeastHalfSpace = vec3(0.707, 0.0, 0.707);
const vec3 northwestHalfSpace = vec3(-0.707, 0.0, 0.707);
const float capSize = 0.03;
const float smoothEdgeTol = 0.005;

vec3 pattern_beachball(vec3 V) {
    vec3 NV = normalize(V);
    // Mirror half of ball across X and Z axes
    float mirror = (NV.x >= 0.0) ? 1.0 : -1.0;
    NV.xz *= mirror;
    // north/south, east/west, northeast/southwest, northwest/southeast
    vec4 distance;
    distance.x = dot(NV, northHalfSpace);
    distance.y = dot(NV, northeastHalfSpace);
    distance.z = dot(NV, northwestHalfSpace);
    // white caps on top and bottom
    distance.w = abs(NV.y) - 1.0 + capSize;
    distance = smoothstep(vec4(0.0), vec4(smoothEdgeTol), distance);
    // red, green, red+green=yellow, and blue stripes
    vec3 surfColor = mix(myBlack, myRed, distance.x);
    surfColor += mix(myBlack, myGreen, distance.y * (1.0 - distance.z));
    surfColor = mix(surfColor, myBlue, 1.0 - distance.y);
    return mix(surfColor, myWhite, distance.w);
}

// Example 4: star with a blue stripe
const vec3 starRed = vec3(0.6, 0.0, 0.0);
const vec3 starYellow = vec3(0.6, 0.5, 0.0);
const vec3 starBlue = vec3(0.0, 0.3, 0.6);
const vec3 myHalfSpace0 = vec3(0.31, 0.95, 0.0);
const vec3 myHalfSpace1 = vec3(-0.81, 0.59, 0.0);
const vec3 myHalfSpace2 = vec3(-0.81, -0.59, 0.0);
const vec3 myHalfSpace3 = vec3(0.31, -0.95, 0.0);
const vec3 myHalfSpace4 = vec3(1.0, 0.0, 0.0);
const float stripeThickness = 0.4;  // 0 to 1
const float starSize = 0.2;         // 0 to ~0.3

vec3 pattern_star(vec3 V) {
    vec4 distVector;
    float distScalar;
    vec3 NV = normalize(V);
    float myInOut = -3.0;
    // five dot products, one per edge of the star: four in a vector, the fifth in a scalar
    distVector.x = dot(NV, myHalfSpace0);
    distVector.y = dot(NV, myHalfSpace1);
    distVector.z = dot(NV, myHalfSpace2);
    distVector.w = dot(NV, myHalfSpace3);
    distScalar = dot(NV, myHalfSpace4);
    // the half-space planes all pass through the origin: offset them to give the star a size
    distVector += starSize;
    distScalar += starSize;
    distVector = smoothstep(0.0, smoothEdgeTol, distVector);
    distScalar = smoothstep(0.0, smoothEdgeTol, distScalar);
    myInOut += dot(distVector, vec4(1.0));
    myInOut += distScalar;
    myInOut = clamp(myInOut, 0.0, 1.0);
    // red star on yellow background
    vec3 surfColor = mix(starYellow, starRed, myInOut);
    // blue stripe down middle
    myInOut = smoothstep(0.0, smoothEdgeTol, abs(NV.z) - stripeThickness);
    return mix(starBlue, surfColor, myInOut);
}

// The patterns are display colours (the course writes them straight to an 8-bit frame): renderers
// that light and encode in linear space decode them first (IEC 61966-2-1).
vec3 procedural_srgb_to_linear(vec3 c) {
    return mix(c / 12.92, pow((c + 0.055) / 1.055, vec3(2.4)), step(vec3(0.04045), c));
}

#ifdef PATTERN
vec3 procedural_color(vec3 V) {
#if PATTERN == 1
    return pattern_bands(V);
#elif PATTERN == 2
    return pattern_checker(V);
#elif PATTERN == 3
    return pattern_beachball(V);
#else
    return pattern_star(V);
#endif
}
#endif
