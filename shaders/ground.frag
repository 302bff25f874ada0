// The ground round the pool: the deck next to it, the far ground beyond, both lit by the sun
// and fading into the sky with distance, so the ground meets the sky's box without a seam.

uniform vec3 u_eye;
uniform vec3 u_deck_colour;
uniform vec4 u_deck;     // the deck's outer edge: x0, z0, x1, z1
uniform float u_haze;    // distance at which the ground is half sky, m

in vec3 v_world;

out vec4 frag_colour;

void main() {
    vec2 p = v_world.xz;
    bool deck = all(greaterThanEqual(p, u_deck.xy)) && all(lessThanEqual(p, u_deck.zw));
    vec3 base = deck ? u_deck_colour : u_ground;
    vec3 lit = base * (0.5 + 0.5 * u_sun.y);
    vec3 ray = v_world - u_eye;
    float d = length(ray);
    float haze = d / (d + u_haze);
    frag_colour = vec4(min(mix(lit, sky(ray / d), haze), vec3(1.0)), 1.0);
}
