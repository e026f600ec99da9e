// Prepended to every kernel file when the library builds a program (DeviceState::program),
// so helpers several stages use are written once.

// Complex product of (re, im) pairs.
inline float2 cmul(float2 a, float2 b) { return (float2)(a.x * b.x - a.y * b.y, a.x * b.y + a.y * b.x); }
