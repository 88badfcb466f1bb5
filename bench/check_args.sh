# Sourced by the bench scripts after their options are parsed: checks RUNS, MODES and EYES, the
# options they share, before anything is built. Needs a `fail MESSAGE` function (exit 2).
[[ $RUNS =~ ^[1-9][0-9]*$ ]] || fail "--runs must be a positive whole number, got '$RUNS'"
for mode in ${MODES//,/ }; do
    case $mode in
        colour|mono) ;;
        *) fail "--modes: unknown mode '$mode' (colour or mono)" ;;
    esac
done
[ -n "${EYES//,/}" ] || fail "--eyes is empty"
[ -n "${MODES//,/}" ] || fail "--modes is empty"
