"""AudioSet label indices used by the AST backend (AST's 527-class AudioSet head).

The speech score is the maximum, in logit space, over the speech family below: a window is as much
speech as its most confident speech label. (Max over logits equals max over the per-label sigmoid
probabilities, since the sigmoid is monotonic; it does not double-count correlated labels as a
noisy-OR would.) Screaming, laughter and the distractor labels are kept for reports, not for the gate.
"""

from __future__ import annotations

SPEECH = 0
MALE_SPEECH = 1
FEMALE_SPEECH = 2
CHILD_SPEECH = 3
CONVERSATION = 4
NARRATION = 5
SHOUT = 8
YELL = 11
SCREAMING = 14
LAUGHTER = 16
MUSIC = 137
MUSICAL_INSTRUMENT = 138
TELEPHONE = 389
TELEPHONE_BELL_RINGING = 390
RINGTONE = 391

SPEECH_FAMILY: tuple[int, ...] = (SPEECH, MALE_SPEECH, FEMALE_SPEECH, CHILD_SPEECH, CONVERSATION, NARRATION,
                                  SHOUT, YELL)
LABEL_MAP: dict[str, int] = {
    "Speech": SPEECH, "Male speech, man speaking": MALE_SPEECH, "Female speech, woman speaking": FEMALE_SPEECH,
    "Child speech, kid speaking": CHILD_SPEECH, "Conversation": CONVERSATION,
    "Narration, monologue": NARRATION, "Shout": SHOUT, "Yell": YELL, "Screaming": SCREAMING,
    "Laughter": LAUGHTER, "Music": MUSIC, "Musical instrument": MUSICAL_INSTRUMENT, "Telephone": TELEPHONE,
    "Telephone bell ringing": TELEPHONE_BELL_RINGING, "Ringtone": RINGTONE,
}
AUDIOSET_CLASSES = 527
