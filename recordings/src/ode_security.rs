//! IEEE 1609.2 security result codes, as the ODE logs number them (the
//! `dot3` result codes; 1 is "unknown", what loggers write when they did
//! not verify).

/// Names of codes 0 to 35.
const NAMES: [&str; 36] = [
    "success",
    "unknown",
    "inconsistentInputParameters",
    "spduParsingInvalidInput",
    "spduParsingUnsupportedCriticalInformationField",
    "spduParsingCertificateNotFound",
    "spduParsingGenerationTimeNotAvailable",
    "spduParsingGenerationLocationNotAvailable",
    "spduCertificateChainNotEnoughInformationToConstructChain",
    "spduCertificateChainChainEndedAtUntrustedRoot",
    "spduCertificateChainChainWasTooLongForImplementation",
    "spduCertificateChainCertificateRevoked",
    "spduCertificateChainOverdueCRL",
    "spduCertificateChainInconsistentExpiryTimes",
    "spduCertificateChainInconsistentStartTimes",
    "spduCertificateChainInconsistentChainPermissions",
    "spduCryptoVerificationFailure",
    "spduConsistencyFutureCertificateAtGenerationTime",
    "spduConsistencyExpiredCertificateAtGenerationTime",
    "spduConsistencyExpiryDateTooEarly",
    "spduConsistencyExpiryDateTooLate",
    "spduConsistencyGenerationLocationOutsideValidityRegion",
    "spduConsistencyNoGenerationLocation",
    "spduConsistencyUnauthorizedPSID",
    "spduInternalConsistencyExpiryTimeBeforeGenerationTime",
    "spduInternalConsistencyextDataHashDoesntMatch",
    "spduInternalConsistencynoExtDataHashProvided",
    "spduInternalConsistencynoExtDataHashPresent",
    "spduLocalConsistencyPSIDsDontMatch",
    "spduLocalConsistencyChainWasTooLongForSDEE",
    "spduRelevanceGenerationTimeTooFarInPast",
    "spduRelevanceGenerationTimeTooFarInFuture",
    "spduRelevanceExpiryTimeInPast",
    "spduRelevanceGenerationLocationTooDistant",
    "spduRelevanceReplayedSpdu",
    "spduCertificateExpired",
];

/// The name of a security result code; `None` for codes no log defines.
pub fn security_result_name(code: u8) -> Option<&'static str> {
    NAMES.get(usize::from(code)).copied()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn names() {
        assert_eq!(security_result_name(0), Some("success"));
        assert_eq!(security_result_name(1), Some("unknown"));
        assert_eq!(
            security_result_name(16),
            Some("spduCryptoVerificationFailure")
        );
        assert_eq!(security_result_name(35), Some("spduCertificateExpired"));
        assert_eq!(security_result_name(36), None);
    }
}
