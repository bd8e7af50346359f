"""Generator of speech_train.tsv: families of instructor paraphrases x task-domain objects.

Run: python stargazer/cues/models/make_speech_train.py stargazer/cues/models/speech_train.tsv
(seeded, so the output is reproducible).  A family is one way of phrasing an intent; the
family-grouped folds of `stargazer train speech` hold whole families out.
"""


def main(out_path: str) -> None:
    import random
    rng = random.Random(7)
    OBJ = {
     "lego": ["the brick", "this plate", "the axle", "the small gear", "the connector peg", "the hinge piece"],
     "skate": ["the truck", "the bearing", "the grip tape", "the kingpin", "the bushing", "the deck edge"],
     "clay": ["the rim", "the wall of the bowl", "the coil", "the foot of the pot", "the handle joint", "the glaze"],
     "hmd": ["the strap", "the lens spacer", "the headset cable", "the face cushion", "the tracking camera", "the battery clip"],
     "cook": ["the dough", "the onion", "the knife edge", "the sauce", "the crust", "the pastry fold"],
     "elec": ["the solder joint", "the resistor", "this pin", "the LED", "the header", "the capacitor leg"],
     "wood": ["the dovetail", "the grain", "the glue line", "the chamfer", "the tenon", "the plane blade"],
     "sew": ["the stitch", "the seam", "the hem", "the bobbin", "the needle eye", "the buttonhole"],
    }
    ALL = [o for v in OBJ.values() for o in v]
    PRE = ["", "", "", "okay ", "so ", "now ", "alright, ", "and ", "right, ", "here "]
    SUF = ["", "", "", "", " please", " for a second", " now", " here"]

    F = {"tight": [], "high": [], "none": []}
    def fam(label, name, *templates):
        F[label].append((name, templates))

    # ---------------- tight framing
    fam("tight", "closer-look", "take a closer look at {o}", "let's have a closer look at {o}", "have a closer look here", "we need a closer look at {o}")
    fam("tight", "look-closely", "look closely at {o}", "if you look really closely at {o} you will notice the gap", "look very closely at what happens to {o}", "you have to look closely to see it")
    fam("tight", "zoom-in", "zoom in on {o}", "can we zoom in a bit", "let's zoom into {o}", "zoom in so you can see {o}")
    fam("tight", "attention", "pay close attention to {o}", "watch carefully how I twist {o}", "pay attention to exactly how I press {o}", "watch very carefully what my fingers do")
    fam("tight", "detail", "here is a detail you need to see", "notice the fine detail on {o}", "the details matter here, look at {o}", "let me show you the small details of {o}")
    fam("tight", "get-closer", "get closer to {o}", "move in closer on {o}", "let's get in really close", "come in close on {o}")
    fam("tight", "close-up", "give me a close-up of {o}", "let's get a close-up here", "close-up on {o}", "a close-up shot of {o} would help")
    fam("tight", "small-part", "this part is really small so look carefully", "it's tiny, you have to look carefully", "you might not see it from far away so let's get nearer", "{o} is so small you can barely see it, let's go in")
    fam("tight", "up-close", "let me show you {o} up close", "up close you can see {o}", "see this up close", "let's see {o} up close")
    fam("tight", "focus-in", "let's focus in on {o}", "I want you to focus on this small part", "focus in on my hands", "let's focus on {o} up close")
    fam("tight", "inspect", "inspect {o} closely", "let's inspect this closely", "examine {o} carefully, right up close", "examine the surface of {o} in detail")
    fam("tight", "bigger", "make {o} bigger on the screen", "fill the frame with {o}", "let's see {o} larger", "magnify {o} so everyone can see")
    fam("tight", "precise-hands", "watch my fingertips very closely here", "see exactly how my fingertips press {o}", "observe precisely what my hand is doing with {o}", "follow my fingers closely as I fold {o}")
    fam("tight", "hard-to-see", "it's hard to see from here, let's get nearer", "can you see {o}? let's go closer", "from this far you can't really see {o}", "you can't see it well from back there, let's move in")
    fam("tight", "tight-shot", "tighter shot on {o}", "frame {o} tightly", "tighten up on my hands", "a tight shot of {o}")
    fam("tight", "look-closer", "look closer at {o}", "if you look closer, {o} has a little notch", "looking closer you can see {o}", "look a little closer here")
    fam("tight", "nearer-view", "a nearer view of {o}", "let's view {o} from nearer", "bring the view nearer to {o}", "we need a nearer look")
    fam("tight", "fine-work", "this is fine work so let's see it in detail", "this step is delicate, watch it in detail", "for this fiddly bit let's get a detailed view", "the delicate part comes now, see it in detail")

    # ---------------- high angle
    fam("high", "from-above", "look from above", "let's look at {o} from above", "see {o} from above", "from above it looks like this")
    fam("high", "top-down", "a top-down view of {o}", "let's switch to a top down view", "top down on {o}", "view the whole thing top down")
    fam("high", "birds-eye", "here is a bird's eye view", "bird's-eye view of {o}", "show it from a bird's eye perspective", "a bird's eye view helps here")
    fam("high", "overhead", "let's get an overhead shot", "an overhead view of {o} helps", "view {o} from overhead", "overhead view please")
    fam("high", "from-the-top", "look at it from the top", "from the top you can see how {o} lines up", "let's see {o} from the top", "seen from the top it's a square")
    fam("high", "look-down", "look straight down at {o}", "look down on {o} from high up", "if we look down onto the table from up high", "looking straight down on the work")
    fam("high", "high-angle", "switch to a high angle", "a high angle shot of {o}", "show {o} from a higher angle", "let's take this from a high angle")
    fam("high", "map-view", "a plan view of the layout", "show the whole layout from overhead like a map", "like a map, see everything from above", "view the board like a floor plan")
    fam("high", "camera-up", "raise the camera up high and look down", "go up high and point down at {o}", "get the camera above {o}", "put the camera high above the table")
    fam("high", "directly-above", "from directly above you'll see the pattern", "directly above {o} you can see how it's aligned", "look at it directly from above", "right over the top, looking down")
    fam("high", "vertical", "a vertical view onto the bench", "look vertically down at {o}", "shoot straight down on {o}", "straight down view of {o}")
    fam("high", "up-top", "to see the arrangement, view it from up top", "from up top, {o} lines up", "an up top view of {o}", "let's see this from up top")
    fam("high", "ceiling", "imagine looking from the ceiling", "as if seen from the ceiling", "from the ceiling the pieces form a square", "a view from the ceiling down")
    fam("high", "top-view", "top view please", "give me the top view of {o}", "the top view shows the symmetry", "switch to the top view")
    fam("high", "downward-perspective", "a downward perspective on {o}", "let's look downward on the whole bench", "a downward view shows the layout", "view it downward from high above")
    fam("high", "over-the-shoulder-high", "look over the top of my hands from high up", "from high above my hands you see the pattern", "see my hands from high overhead", "up above my hands, looking down")
    fam("high", "aerial", "an aerial view of {o}", "let's get an aerial shot of the bench", "aerial perspective please", "like a drone shot, from way up")

    # ---------------- none (ordinary narration + hard negatives)
    fam("none", "close-verb", "close the box", "now close the clamp", "close the case and screw it shut", "close the valve before you start", "close the cover over {o}")
    fam("none", "top-noun", "put {o} on top", "the top of the board is smooth", "place the top layer carefully", "the lid sits on top of {o}", "the top layer is the last one")
    fam("none", "looks-like", "it looks good", "looks like {o} is dry", "this looks a bit messy", "it looks like we are almost done", "that looks about right")
    fam("none", "zoom-other", "the motor zooms when you flip the switch", "we can discuss it on zoom after class", "the car zooms down the ramp", "join our zoom meeting on friday")
    fam("none", "above-location", "the shelf above the bench holds the screws", "hang it above the door", "keep the oven above two hundred degrees", "as I mentioned above, use fresh glue", "store {o} above the sink")
    fam("none", "high-other", "set the heat to high", "high quality glue works best", "the voltage is too high for {o}", "raise the stool a bit higher", "the water level is too high")
    fam("none", "closer-other", "move the pieces closer together", "bring the edges closer to each other", "we're closer to finishing now", "push {o} closer to the wall", "slide {o} closer to the middle")
    fam("none", "details-other", "I'll explain the details later", "don't worry about the details now", "the details are in the manual", "we'll skip the details for {o}")
    fam("none", "steps", "now attach {o}", "next we need {o}", "screw in {o}", "let it dry for ten minutes", "that's it for today", "first we prepare {o}", "then fix {o} in place", "repeat this for the other side")
    fam("none", "careful", "be careful, the iron is hot", "mind your fingers", "careful with the sharp edge", "wear gloves for this step")
    fam("none", "down-up", "put {o} down", "turn it upside down", "flip the board over", "pick {o} up from the table", "set {o} down on the mat")
    fam("none", "greetings", "thanks for watching", "welcome to the workshop", "hi everyone, today we build a skateboard", "see you next time", "let me know if you have questions")
    fam("none", "view-opinion", "from my perspective this is the easiest way", "in my view this glue is better", "from a beginner's point of view this is hard", "in my opinion {o} is the best part")
    fam("none", "overhead-other", "the overhead costs are low", "hang the tools on the overhead rack", "the overhead light is a bit dim", "lift {o} overhead to stretch")
    fam("none", "focus-lens", "adjust the focus wheel on the headset", "turn the dial until the lenses are in focus", "focus the projector before starting", "stay focused, this takes a while")
    fam("none", "look-at-doc", "look at the recipe for the amounts", "look at the instructions in the box", "have a look at the manual later", "look up the part number online")
    fam("none", "raise-lift", "lift {o} up", "raise the lid", "hold it up high so it drains", "lift the board off the bench")
    fam("none", "tighten", "tighten the screw", "tighten the strap of the headset", "tighten {o} a quarter turn", "tighten the kingpin nut")
    fam("none", "closely-other", "these two steps are closely related", "follow the instructions closely", "the pieces fit closely together", "stick closely to the recipe")
    fam("none", "topping", "add the topping at the end", "the top coat needs a day to cure", "top up the water", "sprinkle cheese on top")
    fam("none", "cover-shut", "shut the lid", "seal the jar tightly", "snap the cover shut on {o}", "put the lid back on")
    fam("none", "near-far", "keep {o} near the edge", "place the brick near the corner", "the switch is near the battery", "far from the heat is better")
    fam("none", "angle-other", "cut it at a forty five degree angle", "hold the knife at a shallow angle", "the angle of {o} should be ninety degrees", "bend {o} at a right angle")
    fam("none", "see-result", "you can see it works now", "as you can see the light turns on", "see, it spins freely", "now the headset fits nicely")
    fam("none", "small-other", "use a small brush for {o}", "a small amount of glue is enough", "cut the dough into small pieces", "the small screws go in the bag")

    fam("tight", "microscope", "let's look at {o} like under a microscope", "put {o} under the magnifying glass", "as if through a magnifier, see {o}", "a magnified view of {o}")
    fam("tight", "really-see", "I really want you to see how {o} fits", "so you can really see {o}, let's go in", "you need to really see what happens to {o} here", "I want you to see every little bit of {o}")
    fam("tight", "push-in", "go in on {o}", "push in on my hands", "punch in on {o}", "move the camera in on {o}")
    fam("high", "from-high-up", "from high up you see {o} in context", "let's view it from high up", "a high up view of the table", "let's go high up and look at {o}")
    fam("high", "hover-over", "hover right over {o} and look down", "position the camera over the table looking down", "over the bench, pointing down", "hang the view over {o}, facing down")
    fam("high", "top-perspective", "a top perspective of {o}", "the top perspective shows the layout", "from a top perspective {o} is easier to see", "switch to a top perspective")
    fam("none", "upper", "the upper layer goes first", "screw on the upper bracket", "use the upper shelf for {o}", "the upper part of {o} is thinner")
    fam("none", "closing", "some closing remarks before we finish", "the closing step is sanding {o}", "we are closing in on the end of the build", "close the window if it gets cold")
    fam("none", "top-other", "this glue has top quality", "top tip: use fresh batteries", "on top of that, {o} is cheap", "run the motor at top speed")
    fam("none", "high-other2", "give me a high five", "cook it on high heat", "a high pitched sound means {o} is working", "the stack is getting high")
    fam("none", "look-other2", "I look forward to your comments", "look out for sharp edges on {o}", "look for the arrow on the box", "you'll want to look up the manual")
    fam("none", "watch-other", "watch out for the hot glue", "watch the video linked below", "keep watching for part two", "watch the timer while {o} bakes")

    fam("tight", "good-look", "get a good look at {o}", "take a proper look at {o}", "have a really good look at how {o} sits", "so you get a good look at {o}, let's go in")
    fam("tight", "carefully", "look carefully, {o} has a small groove", "look carefully at how I fold {o}", "if you look carefully, {o} is slightly bent", "carefully look at {o}")
    fam("high", "down-onto", "angle the camera down onto {o} from above", "tilt down onto the bench from high up", "point the camera down from the top", "aim down at {o} from overhead")
    fam("high", "whole-workspace", "see my whole workspace from above", "let's look at the work from above it", "an above view of everything on the bench", "look at all the parts from overhead at once")
    fam("none", "see-other", "see you next week", "let's see if it works", "we'll see how {o} turns out", "see the manual for the wiring diagram")
    fam("none", "lines-up", "make sure {o} lines up with the hole", "line up {o} with the edge", "the holes need to line up", "check that {o} is lined up straight")
    fam("none", "explain-later", "I'll explain this part in the next video", "we'll cover {o} in detail next time", "more on {o} later", "the theory behind {o} is in the description")
    fam("none", "read-label", "check the label on {o}", "read the numbers on the box", "the size is printed on the label", "look at the sticker to find the model number")
    fam("none", "move-things", "move the lamp closer to {o}", "pull the bench over here", "push the tray back", "bring the bowl nearer to the edge")

    fam("tight", "attention-how", "pay more attention to how I hold {o}", "pay more attention to the way I cut {o}", "give some extra attention to how my fingers move", "pay extra attention to how I press {o}", "more attention on how I shape {o}, please")
    fam("none", "skip-ahead", "we'll zoom through the sanding quickly", "let's speed through the boring bit", "fast forward past the drying", "skip ahead to the painting", "let's rush through this step")

    fam("tight", "see-how-small", "see how small {o} is", "notice how tiny {o} is, let's get closer", "look how thin {o} is up close", "you can see how fine {o} is when we get close")
    fam("tight", "zoom-variants", "zoom closer on {o}", "a bit more zoom on {o}", "zoom way in", "more zoom please")
    fam("tight", "camera-closer", "camera, come closer", "bring the camera closer to {o}", "could the camera move nearer to my hands", "move the camera in near {o}")
    fam("tight", "cant-see", "I'm not sure you can see {o} from there", "it's probably too small to see on the video, let's go in", "viewers won't see {o} unless we get closer", "from back there you'll miss {o}")
    fam("tight", "study", "study {o} carefully", "study how my fingers grip {o}", "study the shape of {o} closely", "carefully study this step")
    fam("tight", "close-eye", "keep a close eye on {o}", "keep your eyes on my fingertips", "eyes on {o}, watch closely", "keep a close eye on how I turn {o}")
    fam("high", "as-seen-from-above", "show the bench as seen from above", "this is what it looks like from above", "how {o} looks from up above", "here's how it looks seen from above")
    fam("high", "overhead-variants", "overhead please", "go overhead", "take it overhead", "let's get overhead on {o}")
    fam("high", "top-down-variants", "top down would be better here", "can we go top-down", "a top down angle on {o}", "let's do this one top down")
    fam("high", "look-down-variants", "look down at it from the top", "let's look down on it", "peek down on {o} from above", "let's look down over the whole thing")
    fam("high", "layout-overview", "to show the layout, go up high", "we need to see the arrangement from high up", "to see the pattern, view it from overhead", "for the layout, a view from above works best")
    fam("high", "high-camera", "camera up high please", "move the camera high and look down", "raise the camera above my head and point it down", "lift the camera up over the bench")
    fam("none", "steps-lego", "snap the two bricks together", "slot the axle through the wheel", "press the plate down firmly", "add the red piece on the left side")
    fam("none", "steps-clay", "wait until the clay is leather hard", "wet your hands before centering", "trim the foot with the loop tool", "smooth the rim with a sponge")
    fam("none", "steps-elec", "connect the red wire to the plus terminal", "heat the pad before adding solder", "clip the extra leg off", "check the polarity of {o}")
    fam("none", "steps-cook", "preheat the oven", "chop the onion finely", "season with salt and pepper", "let the dough rise for an hour")
    fam("none", "steps-hmd", "put on the headset and adjust the strap", "pair the controllers", "set the play area boundary", "clean the lenses with a soft cloth")
    fam("none", "steps-skate", "put the bearings into the wheels", "screw the truck onto the deck", "cut the grip tape along the edge", "tighten the axle nut")
    fam("none", "close-other2", "it's close to done", "that's close enough", "close the app on the headset", "stay close to the line when cutting")
    fam("none", "eye-other", "keep an eye on the time", "keep an eye on the oven", "by eye it looks level", "the eye of the needle is small")
    fam("none", "from-above-other", "the light comes from above", "dust falls from above so cover it", "the rule from above still applies", "the order comes from above")
    fam("none", "down-other", "write down the measurements", "calm down, it's easy", "press down firmly on {o}", "slow down when you reach the corner")
    fam("none", "camera-other", "the headset has four tracking cameras", "scan the code with your phone camera", "the camera app needs permission", "keep the tracking camera clean")

    # ---------------- round 3: hedged / formal / casual registers, sewing, more hard negatives
    fam("tight", "hedged-closer", "would it be possible to get nearer to {o}", "I wonder if we could see {o} a bit closer", "it might be worth going in closer on {o}", "maybe we could get a closer angle on {o}", "I think a closer view of {o} would really help")
    fam("tight", "formal-detail", "it is essential that you observe {o} in detail", "kindly observe {o} at close range", "one should examine {o} at close range", "please note the detail of {o} from close by", "I would ask you to inspect {o} very closely")
    fam("tight", "casual-in", "get in there on {o}", "right up on {o}, yeah", "let's get all up in {o}", "go in nice and tight on {o}", "get your nose right up to {o}")
    fam("tight", "viewers-see", "so the people at home can actually see {o}, let's move in", "for everyone watching, here's {o} up close", "so viewers can make out {o}, come in closer", "the audience needs to see {o} properly, zoom in")
    fam("tight", "macro", "a macro shot of {o}", "let's do a macro of {o}", "macro view on {o} please", "an extreme close-up of {o}")
    fam("tight", "magnify-verbs", "enlarge the view of {o}", "blow up {o} on screen", "make the picture bigger around {o}", "increase the magnification on {o}")
    fam("tight", "crop-tight", "frame tighter around my fingers", "crop in on {o}", "fill the screen with my hands", "keep the frame tight on {o}")
    fam("tight", "watch-how", "watch how my thumb rolls {o}, look closely", "see precisely how I pinch {o}", "look at exactly what my fingers do to {o}", "watch the little motion of my wrist very closely")
    fam("tight", "cant-tell", "you can't tell from here whether {o} is seated, let's go closer", "from this distance {o} looks fine, but up close it isn't", "at this distance you won't notice {o}, so come in", "it's impossible to see {o} from back there")
    fam("tight", "see-better", "let's get a better look at {o}", "to see {o} better, come in", "for a better view of {o}, move in", "we need a better, closer look at {o}")
    fam("high", "hedged-above", "would it be possible to see {o} from above", "I wonder if we could look down on {o} from overhead", "it might be clearer to see {o} from the top", "maybe a view from above would work better for {o}", "I think an overhead view of {o} would really help")
    fam("high", "formal-plan", "it is best to observe the arrangement from directly above", "kindly view the whole bench from overhead", "one should see {o} from above to judge the alignment", "please note the layout, seen from above", "I would ask you to view {o} from a high angle")
    fam("high", "casual-up", "get up top for this one", "go way up and look down at {o}", "pop up above the bench", "jump up high, look down on {o}", "get the camera up over the top of it")
    fam("high", "viewers-layout", "so the people at home can see the layout, go overhead", "for everyone watching, here's the whole bench from above", "so viewers can see how the pieces are arranged, look down from the top", "the audience needs the overview, show it from above")
    fam("high", "flat-lay", "a flat lay view of the parts", "lay it out flat and look straight down", "like a flat lay photo, from above", "a flat lay of {o} and the tools")
    fam("high", "overview-above", "an overview from above of {o}", "give me the overview from up high", "the big picture from overhead please", "let's get an overview shot looking down")
    fam("high", "above-the-table", "put the camera above the table looking down", "go above {o} and point straight down", "from above the bench, looking down at {o}", "above the work, facing down")
    fam("high", "see-all-from-top", "to see all the pieces at once, look from the top", "you see the whole pattern when you look from above", "the spacing is clearest from directly overhead", "the symmetry only shows from the top")
    fam("high", "drone-god", "a god's eye view of the table", "a satellite view of the bench", "as if from a drone, looking down at {o}", "like looking down from a balcony at {o}")
    fam("high", "downward-verbs", "tilt the camera down from up high", "point the lens down at {o} from above", "look downwards onto {o} from high", "aim straight down at the bench from the top")
    fam("none", "close-lid", "close the lid on {o}", "close the cover of the kit", "close the toolbox when you finish", "close up the bag of screws", "close the oven door gently")
    fam("none", "top-piece", "the top piece is added at the very end", "the top brick finishes the tower", "put the top panel on last", "the top layer of {o} goes on after drying", "the top plate is the final part")
    fam("none", "look-later", "look at the manual after the video", "check the instructions later on", "we'll look into that later", "look over the notes at home", "you can look at the pattern sheet afterwards")
    fam("none", "zoom-past", "zoom past this part, it's boring", "we'll zoom through the waiting", "zoom ahead to the finished piece", "let's zoom on to the next step", "the video will zoom past the sanding")
    fam("none", "above-all", "above all, be patient", "above all, keep your tools clean", "above all else, go slowly", "over and above that, {o} is cheap", "above all, have fun with it")
    fam("none", "closer-other3", "the closer you sew to the edge the neater it looks", "cut closer to the line", "closer to the end it gets easier", "the colours are closer to what I wanted", "hold the needle closer to the tip")
    fam("none", "top-other3", "the top of {o} should be flat", "start from the top and work down", "the top thread is too loose", "wipe the top surface clean", "at the top of the page are the steps")
    fam("none", "look-other3", "look, it already works", "look who's joined the stream", "this look is very modern", "the finished look is up to you", "if it looks wrong, start again")
    fam("none", "high-other3", "turn the blender up to high", "a high setting will burn {o}", "high heat for two minutes", "the kiln gets very high temperatures", "the high voltage side is on the left")
    fam("none", "overhead-other3", "the overhead cabinet holds the glue", "turn off the overhead fan before soldering", "swing {o} overhead", "the overhead lamp makes a glare")
    fam("none", "sewing-steps", "pin the two pieces of fabric together", "thread the needle and tie a knot", "backstitch at the start and the end", "press the seam open with the iron", "change the bobbin when it runs out")
    fam("none", "wood-steps", "clamp the boards and let the glue dry", "sand with the grain, not across it", "mark the cut with a pencil", "drill a pilot hole first", "apply a thin coat of oil")
    fam("none", "hedged-none", "I think we should let {o} rest for a bit", "it might be worth checking {o} again", "maybe we could try a different glue", "would it be possible to pass me the pliers", "I wonder if {o} is dry yet")
    fam("none", "formal-none", "it is essential that you wear eye protection", "kindly ensure {o} is unplugged", "one should always measure twice", "please note that {o} is fragile", "I would ask you to read the safety sheet")
    fam("none", "story", "my grandmother taught me this stitch", "I made my first board ten years ago", "this kit was a gift from a friend", "I tried this last week and it failed", "people often ask me about {o}")
    fam("none", "detail-other3", "I won't go into detail about the chemistry", "the detail of the pattern is up to you", "we'll get into the details of {o} next week", "a detailed list is in the description")
    fam("none", "see-other3", "you can see it fits now", "see, nothing to it", "let's see what happens if we heat it", "you'll see the results tomorrow", "see the link below for the parts")

    fam("tight", "look-fact", "look carefully, {o} is slightly cracked", "look really closely, there's a tiny notch in {o}", "look closer, {o} isn't quite flush", "look very closely, {o} has a hairline gap", "watch closely, {o} moves a little")
    fam("tight", "question-closer", "see that little mark on {o}? let's get closer", "notice how {o} sits? look closer", "do you see the gap in {o}? let's zoom in", "can you spot the flaw in {o}? let's look closely")
    fam("high", "question-above", "see how everything is arranged? let's look from above", "notice the pattern? view it from the top", "do you see the layout? let's go overhead", "can you spot the symmetry? look down from above")
    fam("none", "look-to-find", "look at the chart to find the right size", "look in the box for the spare screws", "look on the back for the serial number", "check the table in the manual for {o}", "look at the recipe card for the timing")
    fam("none", "question-none", "see how easy that was?", "notice how quickly it dries?", "do you see why we sanded first?", "can you guess what comes next?", "did you spot the mistake I made earlier?")
    # ---------------- round 4 (issue #11): the kinds of false cues seen in full takes.  Greetings that
    # announce the lesson, "close" / "top" / "look" / "tight" in other senses as imperatives and nouns,
    # requests to go back to the normal view or wider (none: only tight and high change a modifier),
    # "show you" without a request to come closer, and takes on "take a look" without "closer".
    TASK = ["build a lego crane", "replace skateboard bearings", "throw a clay bowl", "set up a VR headset",
            "bake sourdough bread", "solder a blinking LED kit", "cut a dovetail joint", "sew a zip pouch"]
    fam("none", "greeting-how-to", "hi, I'm going to show you how to {t}", "hello everyone, today I'll show you how to {t}",
        "hey there, in this video we'll learn how to {t}", "hi, my name is Alex and today we {t}", "welcome, this is a quick guide on how to {t}")
    fam("none", "intro-look-at", "today we're going to take a look at how to {t}", "in this lesson we look at how to {t}",
        "this week we're looking at how to {t}", "in today's video I'll walk you through how to {t}", "let's take a look at how you {t}")
    fam("none", "show-you", "let me show you how to attach {o}", "I'll show you the next step", "I'm going to show you where {o} goes",
        "now I'll show you how it all fits", "let me show you what I mean", "I'll show you a trick for {o}")
    fam("none", "close-imperative", "close the gap in {o} with filler", "close the seam with a running stitch", "close the circuit by joining the wires",
        "close the hole with a bit of putty", "close the joint by pressing {o} firmly", "close off the end of {o}")
    fam("none", "close-adjective", "the fit is really close", "hold {o} close to your body", "the two holes sit close together",
        "the colour is a close match", "we're close to the finish line", "keep the clamp close by")
    fam("none", "look-noun", "this gives {o} a brand new look", "a fresh new look for your desk", "I love the look of {o}",
        "for a cleaner look, sand {o} again", "the rustic look works well here", "a whole new look for the old chair")
    fam("none", "look-verb-other", "look for {o} in the kit", "look it up in the booklet", "look out, {o} is hot",
        "it looks like {o} is finished", "look around the shop for a cheaper one", "looking good so far")
    fam("none", "top-verb", "top it with a coat of wax", "top off the jar with water", "top the cake with cream",
        "top up the oil in {o}", "the tops of the bricks must be level", "we topped the frame with a board")
    fam("none", "tight-other4", "pull the knot tight", "a tight fit is what we want", "screw {o} in nice and tight",
        "the lid is on tight", "wind the thread tightly around {o}", "money is tight so use scrap wood")
    fam("none", "back-to-normal", "okay, back to normal", "let's go back to the normal view", "back to the standard shot please",
        "return to the usual view", "that's enough, go back to normal", "back to the default view", "go back to the regular camera",
        "back to where we were", "normal shot again")
    fam("none", "reset-view", "reset the camera", "reset the view to the start", "undo the zoom", "put the camera back where it was",
        "cancel that view", "let's return the camera to its normal position")
    fam("none", "zoom-out-wide", "zoom out a bit", "pull back so we see everything", "go wider please", "a wider shot please",
        "let's zoom back out", "back out to the wide view")
    fam("none", "take-a-look", "let's take a look at the next step", "we'll take a look at {o} later", "let's look at what comes next",
        "let's have a look at the second part", "take a look at the finished piece", "now let's look at the other side")
    fam("none", "outro", "that's it for this video, thanks for watching", "if you liked this, subscribe for more",
        "see you in the next tutorial", "I hope this helped you {t}", "leave a comment if you tried it")

    # ---------------- round 5 (issue #11, family-grouped CV): concepts that lived in one family only
    # (so a fold that held it out had nothing like it), more ways to end a modifier, and more
    # senses of close / top / look / high in instructions.  Written from the fold errors on the
    # training families, not from any test file.
    fam("tight", "show-me-closer", "show me {o} more closely", "can I see {o} closer", "show us a closer picture of {o}",
        "I'd like to see {o} closer", "could you show {o} closer to the camera")
    fam("tight", "lean-in", "lean in on {o}", "lean the camera in towards my hands", "let's lean in and look at {o}",
        "lean in a little closer here")
    fam("tight", "inches-away", "as if you were an inch away from {o}", "put the lens just a few centimetres from {o}",
        "right up against {o} with the camera", "bring the lens almost touching {o}")
    fam("tight", "every-bit-visible", "so every scratch on {o} is visible, go closer", "I want the texture of {o} to be clear, get in close",
        "so the tiny marks on {o} show, come in", "make sure the small print on {o} is readable, move in")
    fam("tight", "narrow-frame", "narrow the shot to just my hands", "just my fingers in the frame please", "only {o} in the shot",
        "cut out everything but {o}", "frame only my hands and {o}")
    fam("tight", "stay-close", "stay in close while I do this", "keep it close on {o} for this step", "hold the close view while I work on {o}",
        "stay tight on my hands for a moment")
    fam("tight", "visible-question", "is {o} visible from there? let's get nearer", "can everyone see that? let's get a closer view",
        "can you make out {o}? come in closer", "is it clear on screen? go in a bit")
    fam("tight", "detail-shot-nouns", "a detail shot of {o}", "the close shot please", "a detailed view of {o} now", "an intimate view of my hands on {o}",
        "close framing on {o}")
    fam("high", "above-head", "show the table as if from above my head", "from over my head you'd see {o} like this",
        "look over my head down onto the table", "up over my head, pointing down at {o}")
    fam("high", "sky-view", "a sky view of the bench", "as if from the sky, looking down", "a view from way above the table",
        "from high in the air you'd see {o} like this")
    fam("high", "top-shot-nouns", "a top shot please", "the overhead shot now", "an overhead angle on {o}", "top angle please",
        "a high shot of the bench")
    fam("high", "look-from-up-there", "let's look at this from up there", "see it from up there looking down", "go up there and look down at {o}",
        "from up there you see every piece")
    fam("high", "higher-camera", "a higher camera position looking down at {o}", "raise the view higher and tilt it down", "higher up, angled down at {o}",
        "take the camera higher and look down")
    fam("high", "downwards-shot", "a shot looking downwards at {o}", "look downwards onto the table", "a downwards angle onto the pieces",
        "point the view downwards at {o} from up high")
    fam("high", "chessboard", "like looking at a chessboard from above", "see the parts like a board game from overhead",
        "a view like a map on the table, from the top", "the grid of pieces from straight above")
    fam("none", "greeting-lesson", "good afternoon and welcome to the class", "hi folks, this one is about how to {t}",
        "in this tutorial you will learn to {t}", "today's project: we {t}", "hello again, I'm Jo and this is how I {t}")
    fam("none", "intro-close-look", "in this video we'll take a closer look at how to {t}", "today we take a close look at how you {t}",
        "this lesson looks closely at how to {t}", "in this series we look in detail at how to {t}", "hi, today a closer look at how to {t}")
    fam("none", "close-verb5", "close the zipper on the pouch", "close the drawer so nothing falls out", "close the clasp on {o}",
        "close the browser tab with the manual", "close the clamp jaws around {o}")
    fam("none", "top-noun5", "the top edge of {o} must be straight", "the top side faces up", "turn it top side down",
        "the top and bottom pieces are the same", "top it with a second layer")
    fam("none", "look-sense5", "give {o} a polished look", "the look we are going for is rustic", "look at the clock, ten minutes left",
        "look, I made a small mistake there", "this looks much better now")
    fam("none", "back-normal5", "that's it for the close-up, back to normal", "okay, regular view again", "go back out",
        "back to the full view", "return to the main shot", "we're done with the top view, go back", "enough of the overhead, back to normal",
        "thanks, you can go back to the normal angle")
    fam("none", "wide-again", "show the whole bench again", "let's see everything again", "wide shot please", "pull the camera back",
        "widen the view a bit", "step back so the whole table is in view")
    fam("none", "high-sense5", "a high gloss finish looks best", "this is the high end model", "the glue is on the high shelf",
        "the pressure is too high", "set the speed to high and wait")
    fam("none", "above-sense5", "the temperature should stay above twenty degrees", "the line above the mark is for the next cut",
        "cut the thread just above the knot", "the hole goes above the hinge")
    fam("none", "narration-see", "as you can see the glue turns clear", "you'll notice it gets warm", "watch as the colour changes over a minute",
        "see, {o} is nice and level", "you can tell it's dry when it goes pale")
    fam("none", "close-adj5", "keep your fingers close together", "the two lines are close but not touching", "it was a close one",
        "close to the edge is where it breaks", "stand close to the bench")

    # registers the speech recogniser produces: fillers, repeats, context before or after
    FILL = ["um ", "uh ", "so um ", "okay so uh ", "right so ", "yeah so ", "and uh ", "alright um ", "you know ", "so basically "]
    CTX_PRE = ["this is the tricky bit so ", "now that the glue is set ", "before we move on ", "okay this part matters so ",
               "once that's done ", "while I do this ", "as I said earlier ", "this step is where people go wrong so "]
    CTX_SUF = [" and then we'll carry on", " before we move on", " while I do this", " because it matters later",
               " if that makes sense", " okay", " alright", " and then the next step"]

    def register(s):
        r = rng.random()
        if r < 0.15:
            return rng.choice(FILL) + s
        if r < 0.25:
            return rng.choice(CTX_PRE) + s
        if r < 0.35:
            return s + rng.choice(CTX_SUF)
        if r < 0.42:
            w = s.split()
            i = rng.randrange(min(3, len(w)))
            return " ".join(w[:i + 1] + w[i:])
        return s

    def expand(families):
        """Sentences of ``families``: each template with 3 objects (or 2 / 1 without), prefix, suffix, register."""
        out = []
        for label, fams in families.items():
            for name, templates in fams:
                for t in templates:
                    if "{o}" in t:
                        objs = rng.sample(ALL, 3)
                    elif "{t}" in t:
                        objs = rng.sample(TASK, 3)
                    else:
                        objs = [None, None] if label != "none" else [None]
                    for o in objs:
                        s = t.format(o=o, t=o) if o else t
                        s = rng.choice(PRE) + s + rng.choice(SUF)
                        s = register(s)
                        s = s[0].upper() + s[1:] if rng.random() < 0.6 else s.lower()
                        out.append((label, name, s))
        return out

    rows = expand(F)

    # ---------------- round 6 (issue #11, family-grouped CV): more families in the style of real
    # instructors for the concepts the folds still missed (tight: closer / tight / detail / frame
    # filling / close range said in other words; high: overhead, above, top-down, looking down said
    # in other words) and more hard negatives of the kinds the issue names (greetings, "close" in
    # other senses, "look" / "see" / "focus" / "detail" without a request, back to normal, "from the
    # top" as "again").  Generated after the earlier rounds with the same generator, so the
    # sentences of rounds 1-5 are unchanged; written from the fold errors, not from any test file.
    F = {"tight": [], "high": [], "none": []}
    fam("tight", "closer-please", "closer please", "a bit closer on {o}", "come closer to {o}", "even closer, yeah", "can we get closer to {o}")
    fam("tight", "in-tight", "in tight on {o}", "nice and tight on my hands", "get tight on {o}", "tight on the work please")
    fam("tight", "zoom-polite", "could you zoom in on {o} for me", "would you mind zooming in", "can we have a zoom on {o}", "I'd like a zoom on {o}")
    fam("tight", "eye-next-to", "bring your eyes closer to {o}", "put your eye right next to {o}", "as if your eye were right at {o}", "imagine your face right next to {o}")
    fam("tight", "frame-fill2", "let {o} take up the whole picture", "make {o} fill the screen", "I want {o} big in the frame", "the whole frame should be {o}")
    fam("tight", "close-range2", "at close range {o} looks different", "from close range you can see {o}", "let's see {o} at close range", "a close range view of {o}")
    fam("tight", "magnify2", "enlarge {o} on the screen", "make it bigger so you can see it", "magnify the picture of {o}", "a magnified shot of my hands")
    fam("tight", "miss-detail", "you'll miss the detail unless we go closer", "without getting closer you won't see {o}", "it's too small to see from here, get nearer", "from far away {o} is invisible, let's go in")
    fam("tight", "scrutinise", "scrutinise {o} carefully", "look at {o} under close scrutiny", "examine {o} really closely", "let's look at {o} in fine detail")
    fam("tight", "watch-fingers", "watch my fingers closely as I tie {o}", "keep watching closely how my thumb moves", "follow closely how I wrap {o}", "look closely at my hands now")
    fam("tight", "camera-nearer", "get the camera nearer to {o}", "the camera should be nearer my hands", "camera nearer please", "bring the shot nearer to {o}")
    fam("tight", "detail-ask", "can we see the detail on {o}", "show the fine detail of {o}", "I need you to see the detail here", "let's get the details of {o} on screen")
    fam("high", "overhead2", "from overhead you can see {o}", "an overhead look at the bench", "shoot {o} from overhead", "overhead on the work please")
    fam("high", "above-ask", "can we see it from above", "show me {o} from above", "I'd like to see the layout from above", "above view please")
    fam("high", "look-down-ask", "let's look down at the work", "look down at {o} from up high", "from high up, look down on the bench", "a look down onto the table")
    fam("high", "flat-lay2", "lay everything out and shoot it from above", "a flat lay shot of {o} from the top", "the parts laid out, seen from overhead", "flat lay from above please")
    fam("high", "camera-overhead", "put the camera overhead", "camera over the table pointing down", "move the camera above {o} and look down", "mount the view right above the bench")
    fam("high", "top-down2", "top-down on my hands", "give me top-down on {o}", "top-down shot please", "let's go top-down on the layout")
    fam("high", "birds-eye2", "bird's eye on {o}", "a bird's-eye shot of the table", "bird's eye please", "like a bird above the bench")
    fam("high", "vantage", "from a high vantage point you see {o}", "a high vantage point on the table", "get a higher vantage point looking down", "from high above, {o} makes sense")
    fam("none", "greeting6", "hi and welcome back to the channel", "hey guys, welcome back", "hi, thanks for joining me today",
        "good morning everyone, today we {t}", "welcome back, in this one we {t}")
    fam("none", "close-sense6", "close the zip and turn it inside out", "close the jar before you shake it", "close up the last gap with clay",
        "close the hinge slowly", "close the loop with a knot")
    fam("none", "close-near6", "keep the glue close at hand", "the shop is close to my house", "sit close to the light",
        "the wires run close to {o}", "the measurements are close enough")
    fam("none", "look-no-ask6", "let's look at why this works", "look, that's the whole trick", "you look at the pattern and pick a colour",
        "I'll look for a smaller screw", "looks like {o} needs more glue")
    fam("none", "back-normal6", "back to the normal shot please", "let's go back to how it was", "normal view again please",
        "you can go back out now", "back to the usual angle", "okay that's enough zoom, go back")
    fam("none", "detail-mention6", "I'll go into more detail in the next video", "there's a detailed guide in the description",
        "the detail work comes later", "details about {o} are in the notes")
    fam("none", "from-above6", "the instructions came from above", "water drips from above so cover {o}", "the heat comes from above in this oven",
        "the pressure from above holds it")
    fam("none", "overhead-motion6", "swing the rope overhead", "raise your arms overhead and stretch", "lift {o} overhead", "throw the cloth overhead")
    fam("none", "from-the-top6", "from the top, let's try it again", "go over it once more from the top", "start at the top of the pattern",
        "the top row comes first", "let's run it from the top")
    fam("none", "high-sense6", "aim high with your first project", "the shelf is too high for me", "hold {o} high so it drips off",
        "prices are high this year")
    fam("none", "see-narration6", "you see how it bends", "see how the clay rises", "and you see it's already dry", "notice how the glue spreads over {o}")
    fam("none", "focus-other6", "focus on keeping the speed steady", "the focus today is on {o}", "I want you to focus on your breathing",
        "stay focused on the pattern")
    fam("none", "study-other6", "studies show this glue lasts longer", "I studied pottery in college", "study the manual before you start")
    rows += expand(F)

    # never train on a sentence of the test files (compared without case and punctuation)

    import os, re
    norm = lambda t: " ".join(re.sub(r"[^\w'\- ]+", " ", t.lower()).split())
    here = os.path.dirname(os.path.abspath(__file__))
    seen = set()
    for name in ("speech_dev.tsv", "speech_holdout.tsv", "speech_final.tsv", "speech_blind.tsv", "speech_unseen.tsv", "speech_fresh.tsv"):
        with open(os.path.join(here, name)) as fh:
            seen |= {norm(line.split("\t")[-1]) for line in fh.read().splitlines()[1:] if line.strip()}
    out = []
    for r in rows:
        if norm(r[2]) not in seen:
            seen.add(norm(r[2])); out.append(r)
    with open(out_path, "w") as fh:
        fh.write("label\tfamily\tsentence\n")
        for r in out:
            fh.write("\t".join(r) + "\n")
    from collections import Counter
    print(Counter(r[0] for r in out), len(out))


if __name__ == "__main__":
    import sys

    main(sys.argv[1])
