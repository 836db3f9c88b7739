# Sourced by scripts/train_descriptors.sh and scripts/hard_validation.sh: the
# opencv-doc photographs that descriptor training uses beside YorkUrban, one
# list so that both scripts hold out the same images. Natural photographs only
# (no charts, logos, text or chessboards); one image of each stereo/motion
# pair, so that "other image" negatives are not the same physical point. Never
# the test sets: graf1/graf3 are Oxford graf, leuvenA/B another Oxford sequence.
# shellcheck disable=SC2034
training_photos=(aero1.jpg aloeL.jpg apple.jpg baboon.jpg basketball1.png board.jpg box_in_scene.png
                 building.jpg butterfly.jpg ela_original.jpg fruits.jpg home.jpg messi5.jpg orange.jpg
                 squirrel_cls.jpg stuff.jpg)
